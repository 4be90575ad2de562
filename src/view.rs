//! Views of the world: choose a world (scenario, a seeded organisers-like, uniform or procedural
//! configuration),
//! a UAV pose (explicit, or the standard view of a bed side), render it, and summarise what
//! the frame shows (its ground truth). The `render` command is a thin shell over this.

use crate::error::{Error, Result};
use fruitcount_sim::camera::{AisleSide, ViewParams};
use fruitcount_sim::{
    BedId, Camera, CameraProfile, Frame, Hit, Motion, OrganisersWorlds, RenderOptions, Renderer,
    Species, UavPose, World,
};
use nalgebra::Point3;
use serde::Serialize;

/// How a seeded world's plants are placed.
#[derive(Debug, Clone, PartialEq)]
pub enum Generator {
    /// Like the organisers' evaluation worlds, for the mission flown
    /// ([`fruitcount_sim::organisers`]): the default.
    Organisers(OrganisersWorlds),
    /// 30-60 plants in uniformly random slots, each a uniformly random one of the 22 models
    /// ([`fruitcount_sim::PlantConfig::random`]; the default before the organisers' worlds).
    Uniform,
}

impl Default for Generator {
    fn default() -> Self {
        Generator::Organisers(OrganisersWorlds::default())
    }
}

/// The names `--world` takes besides a generator file.
pub const GENERATOR_NAMES: [&str; 2] = ["organisers", "uniform"];

impl Generator {
    /// A generator by name (`organisers`, `uniform`), or else an organisers-generator file
    /// (TOML: its settings over the fitted ones).
    ///
    /// ```
    /// use fruitcount::view::Generator;
    /// assert_eq!(Generator::named("uniform")?, Generator::Uniform);
    /// assert_eq!(Generator::named("organisers")?, Generator::default());
    /// assert!(Generator::named("no_such_world").is_err());
    /// # Ok::<(), fruitcount::Error>(())
    /// ```
    ///
    /// # Errors
    /// [`Error::Usage`] for a name that is neither (listing the names) and for a file whose
    /// settings do not validate (naming the key).
    pub fn named(name_or_path: &str) -> Result<Self> {
        match name_or_path {
            "organisers" => return Ok(Generator::default()),
            "uniform" => return Ok(Generator::Uniform),
            _ => {}
        }
        let path = std::path::Path::new(name_or_path);
        if !path.is_file() {
            return Err(Error::Usage(format!(
                "world `{name_or_path}` is neither a generator ({}) nor a generator file",
                GENERATOR_NAMES.join(", ")
            )));
        }
        let text = std::fs::read_to_string(path).map_err(|e| Error::read(path, e))?;
        let settings = OrganisersWorlds::from_toml_str(&text, &path.display().to_string())
            .map_err(|e| Error::Usage(e.to_string()))?;
        Ok(Generator::Organisers(settings))
    }

    /// Its name in reports: `organisers` (also for one from a file: its settings are in the
    /// run's settings) or `uniform`.
    pub fn name(&self) -> &'static str {
        match self {
            Generator::Organisers(_) => "organisers",
            Generator::Uniform => "uniform",
        }
    }
}

/// Which plant configuration to build the world from.
#[derive(Debug, Clone, PartialEq)]
pub enum WorldSource {
    /// A built-in scenario name or a scenario file.
    Scenario(String),
    /// A seeded configuration of the 22 models, placed by the generator.
    Seeded {
        /// The seed.
        seed: u64,
        /// How the plants are placed.
        generator: Generator,
    },
    /// A seeded configuration of procedurally generated plants.
    Procedural(u64),
}

impl WorldSource {
    /// A seeded world like the organisers' (the default world of missions and evaluations).
    pub fn organisers(seed: u64) -> Self {
        WorldSource::Seeded {
            seed,
            generator: Generator::default(),
        }
    }

    /// Builds the world; an organisers-like world is made for `mission` (one is drawn too
    /// when `None`), the others ignore it.
    ///
    /// # Errors
    /// Unknown scenario names and invalid scenario files; generator settings out of range.
    pub fn build(&self, mission: Option<&crate::plan::MissionSpec>) -> Result<World> {
        Ok(match self {
            WorldSource::Scenario(s) => World::scenario(s)?,
            WorldSource::Seeded {
                seed,
                generator: Generator::Uniform,
            } => World::random(*seed)?,
            WorldSource::Seeded {
                seed,
                generator: Generator::Organisers(settings),
            } => {
                let mission = mission.map(|m| fruitcount_sim::ScenarioMission {
                    plant: m.plant,
                    beds: m.beds.clone(),
                });
                World::organisers(*seed, mission.as_ref(), settings)
                    .map_err(|e| Error::Usage(e.to_string()))?
            }
            WorldSource::Procedural(seed) => World::procedural(*seed)?,
        })
    }
}

/// Where the UAV is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ViewPose {
    /// An explicit level pose of the UAV body: x, y, z (metres), yaw (radians).
    Pose {
        /// Body position.
        position: Point3<f64>,
        /// Yaw, radians.
        yaw: f64,
    },
    /// The standard view of one side of a bed.
    Bed {
        /// The bed.
        bed: BedId,
        /// The aisle.
        side: AisleSide,
        /// Standoff and height.
        view: ViewParams,
    },
}

impl ViewPose {
    /// Resolves to a UAV pose in `world`.
    ///
    /// # Errors
    /// A pose whose body or camera is outside the arena or inside an obstacle.
    pub fn resolve(&self, world: &World, camera: &Camera) -> Result<UavPose> {
        match *self {
            ViewPose::Pose { position, yaw } => {
                let pose = UavPose::level(position, yaw);
                world.greenhouse.check_free_point(&position)?;
                let cam = camera.world_from_camera(&pose).translation.vector;
                world.greenhouse.check_free_point(&Point3::from(cam))?;
                Ok(pose)
            }
            ViewPose::Bed { bed, side, view } => {
                Ok(camera.bed_view(&world.greenhouse, bed, side, &view)?)
            }
        }
    }
}

/// One fruit visible in a frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VisibleFruit {
    /// The species.
    pub species: Species,
    /// The fruit's index in the world (stable for a configuration).
    pub id: u32,
    /// The centroid of its pixels, (u, v).
    pub pixel: [f64; 2],
    /// How many pixels show it.
    pub pixels: usize,
    /// Its centre in the world, metres.
    pub world: [f64; 3],
    /// Its bed.
    pub bed: BedId,
    /// The slot of its plant, 0..3.
    pub slot: usize,
    /// Median depth of its pixels, metres (NaN-free pixels only; null if none).
    pub depth_m: Option<f32>,
    /// Pixel bounding box [u_min, v_min, u_max, v_max], inclusive.
    pub bbox: [usize; 4],
}

/// The ground truth of a frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameTruth {
    /// Every fruit with at least one pixel, by id.
    pub fruits: Vec<VisibleFruit>,
    /// Pixels showing each kind of surface: `nothing`, `ground`, `propeller`, `post`, `pipe`,
    /// `tray`, `earth`, `plant`, `fruit`.
    pub pixel_counts: std::collections::BTreeMap<&'static str, usize>,
}

impl FrameTruth {
    /// Reads the truth off a frame's id image.
    pub fn of(frame: &Frame, world: &World) -> Self {
        struct Acc {
            n: usize,
            su: f64,
            sv: f64,
            depths: Vec<f32>,
            bbox: [usize; 4],
        }
        let mut accs: std::collections::BTreeMap<u32, Acc> = Default::default();
        let mut pixel_counts: std::collections::BTreeMap<&'static str, usize> = Default::default();
        for v in 0..frame.height {
            for u in 0..frame.width {
                let i = v * frame.width + u;
                let hit = Hit::decode(frame.ids[i]);
                let kind = match hit {
                    Hit::Nothing => "nothing",
                    Hit::Ground => "ground",
                    Hit::Propeller(_) => "propeller",
                    Hit::Post => "post",
                    Hit::Pipe => "pipe",
                    Hit::Tray(_) => "tray",
                    Hit::Earth(_) => "earth",
                    Hit::Plant(_) => "plant",
                    Hit::Fruit(_) => "fruit",
                };
                *pixel_counts.entry(kind).or_default() += 1;
                if let Hit::Fruit(f) = hit {
                    let a = accs.entry(f).or_insert(Acc {
                        n: 0,
                        su: 0.0,
                        sv: 0.0,
                        depths: Vec::new(),
                        bbox: [u, v, u, v],
                    });
                    a.n += 1;
                    a.su += u as f64;
                    a.sv += v as f64;
                    if frame.depth[i].is_finite() {
                        a.depths.push(frame.depth[i]);
                    }
                    a.bbox = [
                        a.bbox[0].min(u),
                        a.bbox[1].min(v),
                        a.bbox[2].max(u),
                        a.bbox[3].max(v),
                    ];
                }
            }
        }
        let fruits = accs
            .into_iter()
            .filter_map(|(id, mut a)| {
                let f = world.fruits.get(id as usize)?;
                a.depths.sort_by(f32::total_cmp);
                Some(VisibleFruit {
                    species: f.species,
                    id,
                    pixel: [a.su / a.n as f64, a.sv / a.n as f64],
                    pixels: a.n,
                    world: [f.position.x, f.position.y, f.position.z],
                    bed: f.bed,
                    slot: f.slot,
                    depth_m: a.depths.get(a.depths.len() / 2).copied(),
                    bbox: a.bbox,
                })
            })
            .collect();
        Self {
            fruits,
            pixel_counts,
        }
    }

    /// The truth rule for one fruit of a frame of `size` whose plant plane is `standoff_m`
    /// away (None: any distance): a correct detector must count a fruit of that plane (within
    /// 1 m of it) showing [`SURE_PX`] pixels or more and not cut by the image border, may count
    /// one of the plane showing [`MAYBE_PX`] or more, and must not count the others. Pixel
    /// counts scale by `pixel_scale²` (a camera's focal length over the ICUAS camera's).
    pub fn countable(
        fruit: &VisibleFruit,
        standoff_m: Option<f64>,
        size: (usize, usize),
        pixel_scale: f64,
    ) -> Countable {
        let near = standoff_m.is_none_or(|s| {
            fruit
                .depth_m
                .is_some_and(|d| (f64::from(d) - s).abs() < 1.0)
        });
        let b = fruit.bbox;
        let whole = b[0] > 0 && b[1] > 0 && b[2] + 1 < size.0 && b[3] + 1 < size.1;
        let (px, a2) = (fruit.pixels as f64, pixel_scale * pixel_scale);
        if near && whole && px >= SURE_PX * a2 {
            Countable::Must
        } else if near && px >= MAYBE_PX * a2 {
            Countable::May
        } else {
            Countable::MustNot
        }
    }

    /// The counts of `species` a correct detector may give for a frame whose plant plane is
    /// `standoff_m` away: at least the fruit it must count, at most those it may
    /// ([`FrameTruth::countable`]). This is the detector tests' truth rule.
    pub fn count_bounds(
        &self,
        species: Species,
        standoff_m: f64,
        size: (usize, usize),
        pixel_scale: f64,
    ) -> (usize, usize) {
        let (mut sure, mut maybe) = (0, 0);
        for t in self.fruits.iter().filter(|t| t.species == species) {
            match Self::countable(t, Some(standoff_m), size, pixel_scale) {
                Countable::Must => (sure, maybe) = (sure + 1, maybe + 1),
                Countable::May => maybe += 1,
                Countable::MustNot => {}
            }
        }
        (sure, maybe)
    }

    /// Visible fruit per species, counting only fruits with at least `min_pixels` pixels.
    pub fn counts(&self, min_pixels: usize) -> [usize; 3] {
        let mut c = [0; 3];
        for f in self.fruits.iter().filter(|f| f.pixels >= min_pixels) {
            c[f.species.index()] += 1;
        }
        c
    }
}

/// What the truth rule says of one fruit ([`FrameTruth::countable`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Countable {
    /// A correct detector counts it.
    Must,
    /// Either is right (small, cut by the border, seen edge-on).
    May,
    /// A correct detector does not count it (too small, or off the plant plane).
    MustNot,
}

impl Countable {
    /// Its name in COCO attributes.
    pub fn name(self) -> &'static str {
        match self {
            Countable::Must => "must",
            Countable::May => "may",
            Countable::MustNot => "must_not",
        }
    }
}

/// A fruit showing at least this many pixels (ICUAS camera) must be counted.
pub const SURE_PX: f64 = 150.0;
/// A fruit showing fewer pixels than this must not be; in between (cut by the image border,
/// seen edge-on) either is right.
pub const MAYBE_PX: f64 = 30.0;

/// A rendered view and its truth.
#[derive(Debug, Clone)]
pub struct View {
    /// The UAV pose.
    pub pose: UavPose,
    /// The frame.
    pub frame: Frame,
    /// What it shows.
    pub truth: FrameTruth,
}

/// Renders a view of `world` by a camera with `profile` (its sensor and effects) moving with
/// `motion` during the exposure.
///
/// # Errors
/// A pose outside the arena or inside an obstacle.
pub fn render_view(
    world: &World,
    profile: &CameraProfile,
    pose: &ViewPose,
    motion: &Motion,
    options: &RenderOptions,
) -> Result<View> {
    let camera = profile.camera();
    let pose = pose.resolve(world, &camera)?;
    let renderer = Renderer::new(world, camera);
    let frame = renderer.capture(&pose, motion, options, profile);
    let truth = FrameTruth::of(&frame, world);
    Ok(View { pose, frame, truth })
}

/// Parses three comma-separated finite numbers (`x,y,z`); `what` names them in the error.
///
/// # Errors
/// [`Error::Usage`] for anything else.
pub fn parse_vector(text: &str, what: &str) -> Result<[f64; 3]> {
    let vals: Vec<f64> = text
        .split(',')
        .map(|s| s.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| Error::Usage(format!("{what} `{text}` is not x,y,z (three numbers)")))?;
    match vals[..] {
        [x, y, z] if vals.iter().all(|v| v.is_finite()) => Ok([x, y, z]),
        _ => Err(Error::Usage(format!(
            "{what} `{text}` is not x,y,z (three finite numbers)"
        ))),
    }
}

/// Parses `x,y,z,yaw` (metres, radians).
///
/// # Errors
/// [`Error::Usage`] for anything else.
pub fn parse_pose(text: &str) -> Result<ViewPose> {
    let vals: Vec<f64> = text
        .split(',')
        .map(|s| s.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| Error::Usage(format!("pose `{text}` is not x,y,z,yaw (four numbers)")))?;
    let [x, y, z, yaw] = vals[..] else {
        return Err(Error::Usage(format!(
            "pose `{text}` has {} numbers, expected x,y,z,yaw",
            vals.len()
        )));
    };
    if !yaw.is_finite() {
        return Err(Error::Usage(format!("pose `{text}`: yaw is not finite")));
    }
    Ok(ViewPose::Pose {
        position: Point3::new(x, y, z),
        yaw,
    })
}
