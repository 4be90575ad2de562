//! The greenhouse: 9 shelf units in a 3x3 grid, 3 levels each (27 beds), with their trays,
//! earth, posts and pipes, the arena box and the start pose, derived from the parametric
//! layout in `data/greenhouse.toml`.
//!
//! Bed numbering (the competition's): `bed = 9 c + 3 s + l + 1` for column `c` (by x), shelf
//! `s` (by y) and level `l` (bottom to top).

use crate::error::{Result, SimError};
use crate::geometry::{Aabb, Axis, Cylinder, Shape};
use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};
use std::fmt;

/// The built-in layout, `data/greenhouse.toml`.
pub const GREENHOUSE_TOML: &str = include_str!("../../../data/greenhouse.toml");

/// The number of beds.
pub const BED_COUNT: usize = 27;

/// A bed id, 1..=27.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(try_from = "i64", into = "u8")]
pub struct BedId(u8);

impl BedId {
    /// Checks the id is in 1..=27.
    ///
    /// # Errors
    /// [`SimError::BadBed`] outside that range.
    pub fn new(id: i64) -> Result<Self> {
        if (1..=BED_COUNT as i64).contains(&id) {
            Ok(BedId(id as u8))
        } else {
            Err(SimError::BadBed {
                bed: id,
                max: BED_COUNT,
            })
        }
    }

    /// The bed from its column, shelf and level (each 0..3).
    pub fn from_indices(column: usize, shelf: usize, level: usize) -> Self {
        BedId((9 * column + 3 * shelf + level + 1) as u8)
    }

    /// The id, 1..=27.
    pub fn get(self) -> u8 {
        self.0
    }

    /// The zero-based index, 0..27.
    pub fn index(self) -> usize {
        self.0 as usize - 1
    }

    /// Column (by x), shelf (by y) and level (bottom to top), each 0..3.
    pub fn indices(self) -> (usize, usize, usize) {
        let i = self.index();
        (i / 9, (i / 3) % 3, i % 3)
    }

    /// All 27 beds in order.
    pub fn all() -> impl Iterator<Item = BedId> {
        (1..=BED_COUNT as u8).map(BedId)
    }
}

impl TryFrom<i64> for BedId {
    type Error = SimError;
    fn try_from(v: i64) -> Result<Self> {
        BedId::new(v)
    }
}

impl From<BedId> for u8 {
    fn from(b: BedId) -> u8 {
        b.0
    }
}

impl fmt::Display for BedId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.0)
    }
}

/// Linear RGB in 0..1.
pub type Rgb = [f32; 3];

/// A surface material: `emission + diffuse * light (+ ambient)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Lambert diffuse colour.
    pub diffuse: Rgb,
    /// Emitted colour, added unlit.
    #[serde(default)]
    pub emission: Rgb,
    /// Whether the scene's ambient term applies.
    #[serde(default = "yes")]
    pub ambient: bool,
}

fn yes() -> bool {
    true
}

/// The materials of the world by role.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Materials {
    /// Trays and posts (`a_wood`).
    pub wood: Material,
    /// The earth in the trays.
    pub earth: Material,
    /// Horizontal and vertical pipes.
    pub pipe: Material,
    /// The floor of the greenhouse.
    pub ground: Material,
    /// The plant slab (textured).
    pub plant: Material,
    /// Tomato fruit.
    pub tomato: Material,
    /// Pepper fruit.
    pub pepper: Material,
    /// Eggplant fruit.
    pub eggplant: Material,
    /// The UAV's front-left propeller.
    pub propeller_left: Material,
    /// The UAV's front-right propeller.
    pub propeller_right: Material,
}

/// One directional light.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Light {
    /// The direction towards the light (need not be unit length).
    pub towards: [f64; 3],
    /// The intensity.
    pub intensity: f32,
}

/// Scene lighting.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lighting {
    /// Ambient term added to every lit, untextured surface.
    pub ambient: f32,
    /// Colour of rays that hit nothing.
    pub background: Rgb,
    /// Directional lights.
    pub lights: Vec<Light>,
}

/// The layout file's sections, exactly as in `data/greenhouse.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct Layout {
    pub arena: ArenaLayout,
    pub start: StartLayout,
    pub shelves: ShelvesLayout,
    pub tray: TrayLayout,
    pub earth: EarthLayout,
    pub posts: PostsLayout,
    pub pipes: PipesLayout,
    pub plants: PlantsLayout,
    pub lighting: Lighting,
    pub materials: Materials,
}

/// `[arena]`: the box the UAV must stay in.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct ArenaLayout {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

/// `[start]`: where the UAV starts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct StartLayout {
    pub position: [f64; 3],
    pub yaw: f64,
    pub takeoff_height_m: f64,
}

/// `[shelves]`: the grid of shelf units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct ShelvesLayout {
    pub column_x: [f64; 3],
    pub shelf_y: [f64; 3],
    pub level_z: [f64; 3],
}

/// `[tray]`: the open boxes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct TrayLayout {
    pub size: [f64; 3],
    pub floor_top: f64,
    pub wall_thickness: f64,
}

/// `[earth]`: the earth surface in each tray.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct EarthLayout {
    pub inset_xy: [f64; 2],
    pub z_range: [f64; 2],
}

/// `[posts]`: the wooden posts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct PostsLayout {
    pub diameter: f64,
    pub z_range: [f64; 2],
}

/// `[pipes]`: horizontal and vertical pipes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct PipesLayout {
    pub diameter: f64,
    pub horizontal_z: Vec<f64>,
    pub horizontal_y_range: [f64; 2],
    pub vertical_y: Vec<f64>,
    pub vertical_z_range: [f64; 2],
}

/// `[plants]`: plant slots and the slab size.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct PlantsLayout {
    pub slot_offset_y: [f64; 3],
    pub center_height: f64,
    pub slab_size: [f64; 3],
}

/// One bed: a tray on one level of one shelf unit, with three plant slots.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bed {
    /// The id.
    pub id: BedId,
    /// The tray's outer box.
    pub tray: Aabb,
    /// The earth slab.
    pub earth: Aabb,
    /// Plant centres of slots 0, 1, 2 (ascending y).
    pub slots: [Point3<f64>; 3],
}

impl Bed {
    /// The plant plane's x (the shelf centre line).
    pub fn plant_plane_x(&self) -> f64 {
        self.slots[1].x
    }

    /// The plant centre height.
    pub fn plant_center_z(&self) -> f64 {
        self.slots[1].z
    }
}

/// What a static obstacle is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObstacleKind {
    /// A tray (its outer box) of a bed.
    Tray(BedId),
    /// A wooden post.
    Post,
    /// A horizontal pipe along y.
    HorizontalPipe,
    /// A vertical pipe.
    VerticalPipe,
}

/// A static obstacle: what the UAV must not touch.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Obstacle {
    /// What it is.
    pub kind: ObstacleKind,
    /// Its solid shape.
    pub shape: Shape,
}

/// The greenhouse with every derived box and cylinder.
#[derive(Debug, Clone, PartialEq)]
pub struct Greenhouse {
    /// The parsed layout.
    pub layout: Layout,
    /// The arena.
    pub arena: Aabb,
    /// The 27 beds, index = id - 1.
    pub beds: Vec<Bed>,
    /// Footprints of the 9 shelf units (x, y of the trays, z from the floor to the top rim):
    /// flying above one voids a run.
    pub shelf_units: Vec<Aabb>,
    /// Trays, posts and pipes.
    pub obstacles: Vec<Obstacle>,
}

impl Greenhouse {
    /// The built-in ICUAS 2024 greenhouse.
    ///
    /// # Errors
    /// Only if the built-in data were broken, which the tests rule out.
    pub fn icuas24() -> Result<Self> {
        Self::from_toml_str(GREENHOUSE_TOML, "data/greenhouse.toml")
    }

    /// Parses a layout file's text; `what` names it in errors.
    ///
    /// # Errors
    /// [`SimError::Parse`] for malformed TOML, [`SimError::Invalid`] for sizes that are not
    /// positive or an arena that does not hold the shelves.
    pub fn from_toml_str(text: &str, what: &str) -> Result<Self> {
        let layout: Layout = toml::from_str(text).map_err(|e| SimError::toml(what, text, &e))?;
        Self::from_layout(layout, what)
    }

    /// Derives the geometry from a layout.
    ///
    /// # Errors
    /// [`SimError::Invalid`] for sizes that are not positive or an arena that does not hold
    /// the shelves.
    pub fn from_layout(layout: Layout, what: &str) -> Result<Self> {
        let positive = |name: &str, v: f64| {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(SimError::invalid(
                    what,
                    format!("{name} must be positive, got {v}"),
                ))
            }
        };
        for (i, s) in layout.tray.size.iter().enumerate() {
            positive(&format!("tray.size[{i}]"), *s)?;
        }
        positive("tray.wall_thickness", layout.tray.wall_thickness)?;
        positive("posts.diameter", layout.posts.diameter)?;
        positive("pipes.diameter", layout.pipes.diameter)?;
        for (i, s) in layout.plants.slab_size.iter().enumerate() {
            positive(&format!("plants.slab_size[{i}]"), *s)?;
        }
        let arena = Aabb::new(layout.arena.min.into(), layout.arena.max.into());
        if (0..3).any(|i| arena.size()[i] <= 0.0) {
            return Err(SimError::invalid(what, "the arena is empty"));
        }

        let t = &layout.tray;
        let half = Vector3::new(t.size[0] / 2.0, t.size[1] / 2.0, 0.0);
        let mut beds = Vec::with_capacity(BED_COUNT);
        for id in BedId::all() {
            let (c, s, l) = id.indices();
            let (x, y, z0) = (
                layout.shelves.column_x[c],
                layout.shelves.shelf_y[s],
                layout.shelves.level_z[l],
            );
            let lo = Point3::new(x, y, z0) - half;
            let tray = Aabb::new(lo, lo + Vector3::new(t.size[0], t.size[1], t.size[2]));
            let inset = Vector3::new(layout.earth.inset_xy[0], layout.earth.inset_xy[1], 0.0);
            let earth = Aabb::new(
                Point3::new(tray.min.x, tray.min.y, z0 + layout.earth.z_range[0]) + inset,
                Point3::new(tray.max.x, tray.max.y, z0 + layout.earth.z_range[1]) - inset,
            );
            let pz = z0 + layout.plants.center_height;
            let slots = layout
                .plants
                .slot_offset_y
                .map(|dy| Point3::new(x, y + dy, pz));
            beds.push(Bed {
                id,
                tray,
                earth,
                slots,
            });
        }

        let top_rim = layout.shelves.level_z[2] + t.size[2];
        let mut shelf_units = Vec::new();
        for &x in &layout.shelves.column_x {
            for &y in &layout.shelves.shelf_y {
                shelf_units.push(Aabb::new(
                    Point3::new(
                        x - t.size[0] / 2.0,
                        y - t.size[1] / 2.0,
                        layout.shelves.level_z[0],
                    ),
                    Point3::new(x + t.size[0] / 2.0, y + t.size[1] / 2.0, top_rim),
                ));
            }
        }
        for u in &shelf_units {
            let inside = |x: f64, y: f64| {
                x >= arena.min.x && x <= arena.max.x && y >= arena.min.y && y <= arena.max.y
            };
            if !inside(u.min.x, u.min.y) || !inside(u.max.x, u.max.y) {
                return Err(SimError::invalid(
                    what,
                    "a shelf unit lies outside the arena",
                ));
            }
        }

        let mut obstacles: Vec<Obstacle> = beds
            .iter()
            .map(|b| Obstacle {
                kind: ObstacleKind::Tray(b.id),
                shape: Shape::Box(b.tray),
            })
            .collect();
        let post_r = layout.posts.diameter / 2.0;
        let [pz0, pz1] = layout.posts.z_range;
        for u in &shelf_units {
            for (px, py) in [
                (u.min.x, u.min.y),
                (u.max.x, u.min.y),
                (u.min.x, u.max.y),
                (u.max.x, u.max.y),
            ] {
                obstacles.push(Obstacle {
                    kind: ObstacleKind::Post,
                    shape: Shape::Cylinder(Cylinder {
                        axis: Axis::Z,
                        center: Point3::new(px, py, (pz0 + pz1) / 2.0),
                        radius: post_r,
                        half_length: (pz1 - pz0) / 2.0,
                    }),
                });
            }
        }
        let p = &layout.pipes;
        let pipe_r = p.diameter / 2.0;
        for &x in &layout.shelves.column_x {
            let [y0, y1] = p.horizontal_y_range;
            for &z in &p.horizontal_z {
                obstacles.push(Obstacle {
                    kind: ObstacleKind::HorizontalPipe,
                    shape: Shape::Cylinder(Cylinder {
                        axis: Axis::Y,
                        center: Point3::new(x, (y0 + y1) / 2.0, z),
                        radius: pipe_r,
                        half_length: (y1 - y0) / 2.0,
                    }),
                });
            }
            let [z0, z1] = p.vertical_z_range;
            for &y in &p.vertical_y {
                obstacles.push(Obstacle {
                    kind: ObstacleKind::VerticalPipe,
                    shape: Shape::Cylinder(Cylinder {
                        axis: Axis::Z,
                        center: Point3::new(x, y, (z0 + z1) / 2.0),
                        radius: pipe_r,
                        half_length: (z1 - z0) / 2.0,
                    }),
                });
            }
        }

        Ok(Self {
            layout,
            arena,
            beds,
            shelf_units,
            obstacles,
        })
    }

    /// The bed with this id.
    pub fn bed(&self, id: BedId) -> &Bed {
        &self.beds[id.index()]
    }

    /// The start position on the ground.
    pub fn start_position(&self) -> Point3<f64> {
        self.layout.start.position.into()
    }

    /// The nearest obstacle to `p` and the distance to it.
    pub fn nearest_obstacle(&self, p: &Point3<f64>) -> Option<(&Obstacle, f64)> {
        self.obstacles
            .iter()
            .map(|o| (o, o.shape.distance(p)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
    }

    /// Whether `p` is above (or inside) the footprint of a shelf unit.
    pub fn over_shelf_unit(&self, p: &Point3<f64>) -> bool {
        self.shelf_units
            .iter()
            .any(|u| p.x > u.min.x && p.x < u.max.x && p.y > u.min.y && p.y < u.max.y)
    }

    /// Checks that a point may hold the UAV's camera or body: finite, inside the arena and
    /// not inside an obstacle. (Flying over a shelf unit is the referee's rule, not checked
    /// here: a camera may look from anywhere.)
    ///
    /// # Errors
    /// [`SimError::BadPose`] saying which rule it breaks.
    pub fn check_free_point(&self, p: &Point3<f64>) -> Result<()> {
        let bad = |why: String| SimError::BadPose {
            x: p.x,
            y: p.y,
            z: p.z,
            why,
        };
        if !p.coords.iter().all(|v| v.is_finite()) {
            return Err(bad("not finite".into()));
        }
        if !self.arena.contains(p) {
            let (a, b) = (self.arena.min, self.arena.max);
            return Err(bad(format!(
                "outside the arena x in [{}, {}], y in [{}, {}], z in [{}, {}]",
                a.x, b.x, a.y, b.y, a.z, b.z
            )));
        }
        if let Some(o) = self.obstacle_at(p) {
            return Err(bad(format!("inside an obstacle ({})", o.kind.describe())));
        }
        Ok(())
    }

    /// The first obstacle (in [`Greenhouse::obstacles`]' order) that holds `p`, its surface
    /// included: the obstacle [`Greenhouse::nearest_obstacle`] names when `p` is at distance 0.
    /// Only an obstacle whose bounding box (grown by 1 µm, against rounding) holds `p` can, so
    /// the exact distance is taken of those alone.
    pub fn obstacle_at(&self, p: &Point3<f64>) -> Option<&Obstacle> {
        const SLACK_M: f64 = 1e-6;
        self.obstacles.iter().find(|o| {
            let b = o.shape.aabb();
            (0..3).all(|k| p[k] >= b.min[k] - SLACK_M && p[k] <= b.max[k] + SLACK_M)
                && o.shape.distance(p) <= 0.0
        })
    }
}

impl ObstacleKind {
    /// A short description (`tray of bed 5`, `post`).
    pub fn describe(&self) -> String {
        match self {
            ObstacleKind::Tray(b) => format!("tray of bed {b}"),
            ObstacleKind::Post => "post".into(),
            ObstacleKind::HorizontalPipe => "horizontal pipe".into(),
            ObstacleKind::VerticalPipe => "vertical pipe".into(),
        }
    }
}
