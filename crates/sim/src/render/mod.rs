//! The RGB-D camera renderer: one primary ray per pixel through an analytic scene behind a
//! BVH, Lambert shading with the world's lights, the procedural leaf texture on plant faces,
//! the UAV's front propellers in the top of the image, and Gaussian image noise.
//!
//! Output per frame: RGB (u8, row-major), depth (f32 metres along the optical axis; NaN where
//! nothing is hit or the hit is outside the camera's (near, far) range) and per-pixel object
//! ids ([`Hit`]), so tests and truth files can say exactly what each pixel shows.
//!
//! Performance: bands of 4 rows are rendered in parallel (rayon); within a band, the primary
//! rays are found 16 at a time, in 4×4 pixel packets, and each pixel is then shaded alone. A
//! packet walks the list of its 8×8-pixel tile (made once per frame: every primitive on the
//! tiles its bounds can cover, nearest first; `tiles.rs`) and stops at the first primitive
//! beyond all its hits so far; boxes and the plants' slabs (boxes turned about z) are tested
//! eight lanes per SIMD operation. The packets find
//! exactly the `t` of tracing each ray alone through the BVH (the reference,
//! [`Renderer::render_from_single_rays`]; the BVH's own packet traversal,
//! [`Renderer::render_from_bvh_packets`], is a third way): tests compare them, and fixed views
//! are pinned by digests of their bytes. What the propellers show is the same for every
//! pose, so it is worked out once per renderer, on the box of pixels their blades can reach.
//! Noise is drawn from a fixed table of standard normals indexed by a hash of (seed, pixel),
//! so a frame is a pure function of world, pose and options, whatever the thread count. A band
//! is traced into linear colour first, then developed (depth range, noise, 8 bits) in passes
//! over its pixels that the compiler runs four values at a time where it can.

pub mod develop;
pub mod profile;
mod scene;
pub mod texture;
mod tiles;

use crate::camera::{Camera, UavPose};
use crate::greenhouse::{BedId, Material};
use crate::plant::Side;
use crate::world::World;
pub use develop::{Exposure, Motion};
use nalgebra::{Isometry3, Point3, Vector3};
pub use profile::CameraProfile;
use rayon::prelude::*;
use scene::{Bvh, PACKET, Packet, Prim, PrimShape, V3};
use std::sync::OnceLock;
pub use texture::LeafTexture;
use tiles::Tiles;

/// What a pixel shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Hit {
    /// Nothing (the grey background).
    Nothing,
    /// The greenhouse floor.
    Ground,
    /// The UAV's front-left (0) or front-right (1) propeller.
    Propeller(u8),
    /// A wooden post.
    Post,
    /// A pipe.
    Pipe,
    /// The tray of a bed.
    Tray(BedId),
    /// The earth of a bed.
    Earth(BedId),
    /// A plant slab: index into [`World::plants`].
    Plant(u32),
    /// A fruit: index into [`World::fruits`].
    Fruit(u32),
}

const PLANT_BASE: u32 = 0x1_0000;
const FRUIT_BASE: u32 = 0x100_0000;

impl Hit {
    /// The compact code stored in [`Frame::ids`].
    pub fn encode(self) -> u32 {
        match self {
            Hit::Nothing => 0,
            Hit::Ground => 1,
            Hit::Propeller(i) => 2 + u32::from(i.min(1)),
            Hit::Post => 4,
            Hit::Pipe => 5,
            Hit::Tray(b) => 0x100 | u32::from(b.get()),
            Hit::Earth(b) => 0x200 | u32::from(b.get()),
            Hit::Plant(i) => PLANT_BASE + i,
            Hit::Fruit(i) => FRUIT_BASE + i,
        }
    }

    /// Decodes a code of [`Frame::ids`].
    pub fn decode(code: u32) -> Hit {
        match code {
            0 => Hit::Nothing,
            1 => Hit::Ground,
            2 | 3 => Hit::Propeller((code - 2) as u8),
            4 => Hit::Post,
            5 => Hit::Pipe,
            c if c >= FRUIT_BASE => Hit::Fruit(c - FRUIT_BASE),
            c if c >= PLANT_BASE => Hit::Plant(c - PLANT_BASE),
            c => {
                let bed = BedId::new(i64::from(c & 0xff)).unwrap_or(BedId::from_indices(0, 0, 0));
                if c & 0x200 != 0 {
                    Hit::Earth(bed)
                } else {
                    Hit::Tray(bed)
                }
            }
        }
    }
}

/// Options of one render.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderOptions {
    /// Standard deviation of the Gaussian image noise on 0..1 colour (Gazebo's 0.007).
    pub noise_sigma: f32,
    /// Seed of the noise.
    pub seed: u64,
    /// Whether the UAV's front propellers are drawn.
    pub propellers: bool,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            noise_sigma: 0.007,
            seed: 0,
            propellers: true,
        }
    }
}

/// One rendered RGB-D frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// RGB, 3 bytes per pixel, row-major.
    pub rgb: Vec<u8>,
    /// Depth in metres along the optical axis; NaN = no return.
    pub depth: Vec<f32>,
    /// [`Hit`] codes per pixel.
    pub ids: Vec<u32>,
    /// The camera's optical frame in the world.
    pub world_from_camera: Isometry3<f64>,
}

impl Frame {
    /// What pixel `(u, v)` shows.
    pub fn hit(&self, u: usize, v: usize) -> Hit {
        Hit::decode(self.ids[v * self.width + u])
    }
}

/// Rows rendered together: one packet high.
const BAND: usize = 4;
/// The nearest ray parameter a hit may have.
const T_MIN: f32 = 1e-4;

/// How primary rays go through the hierarchy.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Traversal {
    /// 4×4 pixels at a time through the frame's tile lists ([`Tiles::closest_packet`]).
    Tiles,
    /// 4×4 pixels at a time through the hierarchy ([`Bvh::closest_packet`]).
    Packets,
    /// Each pixel's ray alone ([`Bvh::closest`]): the reference.
    SingleRays,
}

/// Where the ray `origin + t d` meets the floor (the plane z = 0), or infinity.
#[inline]
fn ground_t(origin: V3, d: V3) -> f32 {
    if d.z < 0.0 {
        -origin.z / d.z
    } else {
        f32::INFINITY
    }
}

/// Materials by scene index.
const M_WOOD: u16 = 0;
const M_EARTH: u16 = 1;
const M_PIPE: u16 = 2;
const M_GROUND: u16 = 3;
const M_PLANT: u16 = 4;
const M_FRUIT: u16 = 5; // + species index
const M_PROP: u16 = 8; // + propeller index

/// A light in f32: unit direction towards it and intensity.
#[derive(Debug, Clone, Copy)]
struct Light32 {
    towards: V3,
    intensity: f32,
}

/// A propeller blade: a flat quad in the optical frame.
#[derive(Debug, Clone, Copy)]
struct Blade {
    origin: V3,
    /// Edge vectors: along the blade (root to tip) and across it (the chord at the root).
    along: V3,
    across: V3,
    normal: V3,
    /// Chord at the tip relative to the root.
    taper: f32,
    which: u8,
}

/// Renders frames of one world.
#[derive(Debug, Clone)]
pub struct Renderer {
    camera: Camera,
    bvh: Bvh,
    materials: Vec<Material>,
    lights: Vec<Light32>,
    ambient: f32,
    background: [f32; 3],
    textures: Vec<&'static LeafTexture>,
    blades: Vec<Blade>,
    /// Per blade, the pixels whose rays can meet it.
    blade_pixels: Vec<PixelBox>,
    /// The optical-frame ray's x for each image column and y for each row (z = 1), as
    /// [`Renderer::pixel_ray`] gives them: worked out once, not at every pixel.
    ray_x: Vec<f32>,
    ray_y: Vec<f32>,
    /// What the blades show on every pixel of the box around them: the same for every pose,
    /// so made once, by the first render with the propellers on.
    propellers: OnceLock<std::sync::Arc<PropellerLayer>>,
}

/// The propellers' pixels, for [`Renderer::propeller_layer`].
struct PropellerLayer {
    /// The box around every blade's pixel box.
    area: PixelBox,
    /// Row-major over `area`: the blade's optical depth, shade and propeller, where one is hit.
    hits: Vec<Option<(f32, f32, u8)>>,
}

fn v3(p: &Point3<f64>) -> V3 {
    V3::new(p.x as f32, p.y as f32, p.z as f32)
}

impl Renderer {
    /// Builds the scene of `world` for `camera`.
    pub fn new(world: &World, camera: Camera) -> Self {
        let layout = &world.greenhouse.layout;
        let m = &layout.materials;
        let materials = vec![
            m.wood,
            m.earth,
            m.pipe,
            m.ground,
            m.plant,
            m.tomato,
            m.pepper,
            m.eggplant,
            m.propeller_left,
            m.propeller_right,
        ];
        let mut prims = Vec::new();
        let mut push = |shape: PrimShape, material: u16, hit: Hit, texture: u16| {
            prims.push(Prim {
                shape,
                material,
                id: hit.encode(),
                texture,
            });
        };
        let wall = layout.tray.wall_thickness as f32;
        let floor = layout.tray.floor_top as f32;
        for bed in &world.greenhouse.beds {
            let (lo, hi) = (v3(&bed.tray.min), v3(&bed.tray.max));
            let id = Hit::Tray(bed.id);
            let boxes = [
                (lo, V3::new(hi.x, hi.y, lo.z + floor)),
                (lo, V3::new(lo.x + wall, hi.y, hi.z)),
                (V3::new(hi.x - wall, lo.y, lo.z), hi),
                (lo, V3::new(hi.x, lo.y + wall, hi.z)),
                (V3::new(lo.x, hi.y - wall, lo.z), hi),
            ];
            for (min, max) in boxes {
                push(PrimShape::Box { min, max }, M_WOOD, id, 0);
            }
            push(
                PrimShape::Box {
                    min: v3(&bed.earth.min),
                    max: v3(&bed.earth.max),
                },
                M_EARTH,
                Hit::Earth(bed.id),
                0,
            );
        }
        for o in &world.greenhouse.obstacles {
            let crate::geometry::Shape::Cylinder(c) = o.shape else {
                continue;
            };
            let (axis, c0, c1, along) = match c.axis {
                crate::geometry::Axis::Y => (1u8, c.center.x, c.center.z, c.center.y),
                crate::geometry::Axis::Z => (2u8, c.center.x, c.center.y, c.center.z),
            };
            let (material, hit) = match o.kind {
                crate::greenhouse::ObstacleKind::Post => (M_WOOD, Hit::Post),
                _ => (M_PIPE, Hit::Pipe),
            };
            push(
                PrimShape::Cylinder {
                    axis,
                    c0: c0 as f32,
                    c1: c1 as f32,
                    r: c.radius as f32,
                    lo: (along - c.half_length) as f32,
                    hi: (along + c.half_length) as f32,
                },
                material,
                hit,
                0,
            );
        }
        let slab = layout.plants.slab_size;
        let half = V3::new(slab[0] as f32, slab[1] as f32, slab[2] as f32) * 0.5;
        for (i, p) in world.plants.iter().enumerate() {
            let yaw = p.world_from_model.rotation.euler_angles().2;
            let c = p.world_from_model.translation.vector;
            push(
                PrimShape::Slab {
                    center: V3::new(c.x as f32, c.y as f32, c.z as f32),
                    cos: yaw.cos() as f32,
                    sin: yaw.sin() as f32,
                    half,
                },
                M_PLANT,
                Hit::Plant(i as u32),
                p.texture as u16,
            );
        }
        for f in &world.fruits {
            for b in &f.bodies {
                let yaw = b.rotation.euler_angles().2;
                let clip = match b.side {
                    Side::Both => 0.0,
                    Side::PlusY => 1.0,
                    Side::MinusY => -1.0,
                };
                push(
                    PrimShape::Ellipsoid {
                        center: v3(&b.center),
                        cos: yaw.cos() as f32,
                        sin: yaw.sin() as f32,
                        inv_semi: V3::new(
                            1.0 / b.semi_axes.x as f32,
                            1.0 / b.semi_axes.y as f32,
                            1.0 / b.semi_axes.z as f32,
                        ),
                        clip,
                    },
                    M_FRUIT + f.species.index() as u16,
                    Hit::Fruit(f.index),
                    0,
                );
            }
        }
        let lights = layout
            .lighting
            .lights
            .iter()
            .map(|l| {
                let t = Vector3::from(l.towards).normalize();
                Light32 {
                    towards: V3::new(t.x as f32, t.y as f32, t.z as f32),
                    intensity: l.intensity,
                }
            })
            .collect();
        let textures = (0..crate::config::TEXTURE_VARIANTS)
            .into_par_iter()
            .map(LeafTexture::cached)
            .collect();
        let blades = blades(&camera);
        let blade_pixels = blades.iter().map(|b| blade_pixels(b, &camera)).collect();
        let k = &camera.intrinsics;
        let ray_x = (0..k.width)
            .map(|u| ((u as f64 - k.cx) / k.fx) as f32)
            .collect();
        let ray_y = (0..k.height)
            .map(|v| ((v as f64 - k.cy) / k.fy) as f32)
            .collect();
        Self {
            camera,
            bvh: Bvh::build(prims),
            materials,
            lights,
            ambient: layout.lighting.ambient,
            background: layout.lighting.background,
            textures,
            blades,
            blade_pixels,
            ray_x,
            ray_y,
            propellers: OnceLock::new(),
        }
    }

    /// The camera.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// Makes now what the first frame with propellers would otherwise make (the pixels of
    /// the blades), e.g. on one core while another does something else.
    pub fn warm_up(&self) {
        self.propeller_layer();
    }

    /// Renders the view of a UAV at `pose`.
    pub fn render(&self, pose: &UavPose, options: &RenderOptions) -> Frame {
        self.render_from(&self.camera.world_from_camera(pose), options)
    }

    /// Renders the view of a camera whose optical frame is `world_from_camera`.
    pub fn render_from(
        &self,
        world_from_camera: &Isometry3<f64>,
        options: &RenderOptions,
    ) -> Frame {
        self.render_with(world_from_camera, options, Traversal::Tiles)
    }

    /// [`Renderer::render_from`] with each 4×4 packet of rays descending the BVH instead of
    /// walking a tile list: a second way to the same hits, tested and benchmarked against.
    /// Not for general use.
    #[doc(hidden)]
    pub fn render_from_bvh_packets(
        &self,
        world_from_camera: &Isometry3<f64>,
        options: &RenderOptions,
    ) -> Frame {
        self.render_with(world_from_camera, options, Traversal::Packets)
    }

    /// [`Renderer::render_from`] tracing every pixel's ray alone: the reference that the packet
    /// traversal is tested and benchmarked against. Not for general use.
    #[doc(hidden)]
    pub fn render_from_single_rays(
        &self,
        world_from_camera: &Isometry3<f64>,
        options: &RenderOptions,
    ) -> Frame {
        self.render_with(world_from_camera, options, Traversal::SingleRays)
    }

    fn render_with(
        &self,
        world_from_camera: &Isometry3<f64>,
        options: &RenderOptions,
        traversal: Traversal,
    ) -> Frame {
        let k = self.camera.intrinsics;
        let (w, h) = (k.width, k.height);
        let mut rgb = vec![0u8; w * h * 3];
        let mut depth = vec![f32::NAN; w * h];
        let mut ids = vec![0u32; w * h];
        let noise = normal_table();
        let (near, far) = (k.near_m as f32, k.far_m as f32);
        let (seed, sigma) = (options.seed, options.noise_sigma);
        let view = basis(world_from_camera);
        let across = self.column_parts(view.1);
        let tiles =
            (traversal == Traversal::Tiles).then(|| Tiles::build(&self.bvh.prims, view, &k));
        rgb.par_chunks_mut(w * 3 * BAND)
            .zip(depth.par_chunks_mut(w * BAND))
            .zip(ids.par_chunks_mut(w * BAND))
            .enumerate()
            .for_each_init(
                || vec![0f32; w * 3 * BAND],
                |linear, (b, ((rgb_band, depth_band), id_band))| {
                    let v0 = b * BAND;
                    let rows = depth_band.len() / w;
                    let linear = &mut linear[..rows * w * 3];
                    self.trace_band(
                        (view, &across),
                        v0,
                        rows,
                        options.propellers,
                        traversal,
                        tiles.as_ref(),
                        (linear, depth_band, id_band),
                    );
                    // The depth within the camera's range, and the colour developed: noise
                    // from the table at a hash of (seed, pixel) added, then 8 bits (each pass
                    // a loop the compiler can run several values at a time).
                    for t in depth_band.iter_mut() {
                        let seen = (*t > near) & (*t < far);
                        *t = if seen { *t } else { f32::NAN };
                    }
                    let first = (v0 * w) as u64;
                    for (k, value) in (0u64..).zip(linear.chunks_exact_mut(3)) {
                        let px = first + k;
                        let hsh = mix(seed ^ px.wrapping_mul(0x9e37_79b9_7f4a_7c15));
                        for (c, value) in value.iter_mut().enumerate() {
                            *value += noise[((hsh >> (c * 16)) & 0xffff) as usize] * sigma;
                        }
                    }
                    for (out, &value) in rgb_band.iter_mut().zip(linear.iter()) {
                        *out = eight_bits(value);
                    }
                },
            );
        Frame {
            width: w,
            height: h,
            rgb,
            depth,
            ids,
            world_from_camera: *world_from_camera,
        }
    }

    /// The linear colour (0..1, before noise), the optical depth (infinity for no hit) and the
    /// hit codes of every pixel seen from `world_from_camera`: the sub-frames of an exposure.
    pub(crate) fn linear(
        &self,
        world_from_camera: &Isometry3<f64>,
        propellers: bool,
    ) -> (Vec<f32>, Vec<f32>, Vec<u32>) {
        let k = self.camera.intrinsics;
        let (w, h) = (k.width, k.height);
        let mut rgb = vec![0f32; w * h * 3];
        let mut depth = vec![f32::INFINITY; w * h];
        let mut ids = vec![0u32; w * h];
        let view = basis(world_from_camera);
        let across = self.column_parts(view.1);
        let tiles = Tiles::build(&self.bvh.prims, view, &k);
        rgb.par_chunks_mut(w * 3 * BAND)
            .zip(depth.par_chunks_mut(w * BAND))
            .zip(ids.par_chunks_mut(w * BAND))
            .enumerate()
            .for_each(|(b, ((rgb_band, depth_band), id_band))| {
                let rows = depth_band.len() / w;
                self.trace_band(
                    (view, &across),
                    b * BAND,
                    rows,
                    propellers,
                    Traversal::Tiles,
                    Some(&tiles),
                    (rgb_band, depth_band, id_band),
                );
            });
        (rgb, depth, ids)
    }

    /// Traces the `rows` (≤ [`BAND`]) image rows from `v0`, in packets of 4×4 pixels or ray by
    /// ray, and writes each pixel's linear colour (three values), optical depth (infinity for
    /// no hit) and hit code into `colour`, `depth` and `ids`, row-major over the band's pixels.
    /// The view is the camera's basis and its columns' [`Renderer::column_parts`]. Both
    /// traversals give the same `t` for every pixel.
    fn trace_band(
        &self,
        ((origin, rx, ry, rz), across): ((V3, V3, V3, V3), &[V3]),
        v0: usize,
        rows: usize,
        props: bool,
        traversal: Traversal,
        tiles: Option<&Tiles>,
        (colour, depth, ids): (&mut [f32], &mut [f32], &mut [u32]),
    ) {
        let w = self.camera.intrinsics.width;
        let mut emit = |u: usize, dv: usize, c: [f32; 3], t: f32, id: u32| {
            let i = dv * w + u;
            colour[i * 3..i * 3 + 3].copy_from_slice(&c);
            depth[i] = t;
            ids[i] = id;
        };
        let ray = |u: usize, v: usize| self.pixel_ray(u, v);
        if traversal == Traversal::SingleRays {
            for dv in 0..rows {
                for u in 0..w {
                    let (color, t, id) =
                        self.shade_pixel(origin, rx, ry, rz, ray(u, v0 + dv), props);
                    emit(u, dv, color, t, id);
                }
            }
            return;
        }
        // The world-frame rays' parts of the band's rows (the columns' are the frame's,
        // `across`), and the blades' pixels where the band's rows meet them.
        let down: [V3; BAND] =
            std::array::from_fn(|dv| ry * self.ray_y[(v0 + dv).min(v0 + rows - 1)]);
        let layer = props
            .then(|| self.propeller_layer())
            .filter(|l| v0 < l.area.v.end && l.area.v.start < v0 + rows);
        for u0 in (0..w).step_by(4) {
            let mut packet = Packet {
                origin,
                dir: [rz; PACKET],
                t_best: [f32::NEG_INFINITY; PACKET],
                prim: [u32::MAX; PACKET],
            };
            let mut ground = [f32::INFINITY; PACKET];
            let mut blade: [Option<([f32; 3], f32, u32)>; PACKET] = [None; PACKET];
            let mut valid = 0u32;
            // The blades' pixels, where the packet's columns meet them.
            let layer = layer.filter(|l| u0 < l.area.u.end && l.area.u.start < u0 + 4);
            for lane in 0..PACKET {
                let (u, dv) = (u0 + lane % 4, lane / 4);
                if u >= w || dv >= rows {
                    continue;
                }
                valid |= 1 << lane;
                if let Some(layer) = layer {
                    blade[lane] = layer.at(u, v0 + dv).map(|b| self.blade_colour(b));
                    if blade[lane].is_some() {
                        continue;
                    }
                }
                // rx·x + ry·y + rz·1 for the pixel ray (x, y, 1), from its column's and row's
                // parts (the same products and sums).
                let d = across[u] + down[dv] + rz;
                ground[lane] = ground_t(origin, d);
                packet.dir[lane] = d;
                packet.t_best[lane] = ground[lane];
            }
            match tiles {
                Some(tiles) => tiles.closest_packet(&self.bvh.prims, &mut packet, (u0, v0), T_MIN),
                None => self.bvh.closest_packet(&mut packet, T_MIN),
            }
            while valid != 0 {
                let lane = valid.trailing_zeros() as usize;
                valid &= valid - 1;
                let (color, t, id) = match blade[lane] {
                    Some(b) => b,
                    None => {
                        let hit = (packet.prim[lane] != u32::MAX)
                            .then(|| (packet.t_best[lane], packet.prim[lane]));
                        self.shade_hit(origin, packet.dir[lane], ground[lane], hit)
                    }
                };
                emit(u0 + lane % 4, lane / 4, color, t, id);
            }
        }
    }

    /// Colour, depth (optical z; infinity for no hit) and hit code of one pixel whose
    /// optical-frame ray is `dc` (z = 1), traced alone.
    ///
    /// The propellers are tested first: they sit 0.1-0.4 m from the lens, nearer than any
    /// obstacle can be to a UAV in free space.
    #[inline]
    fn shade_pixel(
        &self,
        origin: V3,
        rx: V3,
        ry: V3,
        rz: V3,
        dc: V3,
        props: bool,
    ) -> ([f32; 3], f32, u32) {
        if props && let Some(b) = self.blade_hit(dc) {
            return b;
        }
        let d = rx * dc.x + ry * dc.y + rz * dc.z;
        // The floor (the plane z = 0) bounds the search: nothing beyond it is seen.
        let t_ground = ground_t(origin, d);
        let hit = self.bvh.closest(origin, d, T_MIN, t_ground);
        self.shade_hit(origin, d, t_ground, hit)
    }

    /// Each image column's part of its pixel rays' world direction, `rx · x` (the frame's x
    /// axis `rx`), for [`Renderer::trace_band`]: a ray is `rx · x + ry · y + rz`.
    fn column_parts(&self, rx: V3) -> Vec<V3> {
        self.ray_x.iter().map(|&x| rx * x).collect()
    }

    /// The optical-frame ray (z = 1) through the centre of pixel `(u, v)`: x = (u − cx) / fx
    /// and y = (v − cy) / fy, worked out in f64 (once per column and row, by [`Renderer::new`]).
    #[inline]
    fn pixel_ray(&self, u: usize, v: usize) -> V3 {
        V3::new(self.ray_x[u], self.ray_y[v], 1.0)
    }

    /// The colour, depth and hit code of a propeller blade on the pixel ray `dc`, if any,
    /// trying every blade.
    #[inline]
    fn blade_hit(&self, dc: V3) -> Option<([f32; 3], f32, u32)> {
        self.blade_on(dc, None).map(|b| self.blade_colour(b))
    }

    /// The optical depth, shade and propeller of the first blade met by the pixel ray `dc`;
    /// given the pixel, only the blades whose pixel boxes hold it are tried.
    #[inline]
    fn blade_on(&self, dc: V3, pixel: Option<(usize, usize)>) -> Option<(f32, f32, u8)> {
        self.blades
            .iter()
            .zip(&self.blade_pixels)
            .find_map(|(b, px)| {
                if let Some((u, v)) = pixel
                    && !px.contains(u, v)
                {
                    return None;
                }
                b.hit(dc).map(|(t, shade)| (t, shade, b.which))
            })
    }

    /// A blade hit's colour, depth and hit code.
    #[inline]
    fn blade_colour(&self, (t, shade, which): (f32, f32, u8)) -> ([f32; 3], f32, u32) {
        let m = &self.materials[(M_PROP + u16::from(which)) as usize];
        (
            m.diffuse.map(|d| d * shade),
            t,
            Hit::Propeller(which).encode(),
        )
    }

    /// Whether a propeller blade covers a pixel inside the convex image polygon `corners`
    /// (in order around it, pixel coordinates as [`crate::camera::Intrinsics::project`]
    /// gives them): the blades are rigid with the camera, so what they hide is the same for
    /// every pose. A bed's fruit area rolled under a blade hides fruit from the detector.
    pub fn propellers_cover(&self, corners: &[(f64, f64)]) -> bool {
        if corners.len() < 3 {
            return false;
        }
        // The polygon's orientation, so that "inside" is one sign of every edge's cross product.
        let area2: f64 = (0..corners.len())
            .map(|i| {
                let (a, b) = (corners[i], corners[(i + 1) % corners.len()]);
                a.0 * b.1 - b.0 * a.1
            })
            .sum();
        let sign = if area2 >= 0.0 { 1.0 } else { -1.0 };
        let inside = |u: f64, v: f64| {
            (0..corners.len()).all(|i| {
                let (a, b) = (corners[i], corners[(i + 1) % corners.len()]);
                sign * ((b.0 - a.0) * (v - a.1) - (b.1 - a.1) * (u - a.0)) >= 0.0
            })
        };
        let layer = self.propeller_layer();
        let width = layer.area.u.len();
        if width == 0 {
            return false;
        }
        layer.hits.iter().enumerate().any(|(k, hit)| {
            hit.is_some()
                && inside(
                    (layer.area.u.start + k % width) as f64,
                    (layer.area.v.start + k / width) as f64,
                )
        })
    }

    /// The blades' pixels, made on first use (in parallel over rows).
    fn propeller_layer(&self) -> &PropellerLayer {
        self.propellers.get_or_init(|| {
            let area = self
                .blade_pixels
                .iter()
                .fold(PixelBox { u: 0..0, v: 0..0 }, |a, b| {
                    if a.u.is_empty() || a.v.is_empty() {
                        b.clone()
                    } else if b.u.is_empty() || b.v.is_empty() {
                        a
                    } else {
                        PixelBox {
                            u: a.u.start.min(b.u.start)..a.u.end.max(b.u.end),
                            v: a.v.start.min(b.v.start)..a.v.end.max(b.v.end),
                        }
                    }
                });
            let hits = area
                .v
                .clone()
                .into_par_iter()
                .flat_map_iter(|v| {
                    area.u
                        .clone()
                        .map(move |u| self.blade_on(self.pixel_ray(u, v), Some((u, v))))
                })
                .collect();
            std::sync::Arc::new(PropellerLayer { area, hits })
        })
    }

    /// The colour, depth and hit code of a ray `origin + t d` whose closest primitive is `hit`
    /// (`t` and index), given where it meets the floor.
    #[inline(always)]
    fn shade_hit(
        &self,
        origin: V3,
        d: V3,
        t_ground: f32,
        hit: Option<(f32, u32)>,
    ) -> ([f32; 3], f32, u32) {
        let Some((t_best, i)) = hit else {
            if t_ground.is_finite() && t_ground > T_MIN {
                let up = V3::new(0.0, 0.0, 1.0);
                return (self.lit(M_GROUND, up, None), t_ground, Hit::Ground.encode());
            }
            return (self.background, f32::INFINITY, 0);
        };
        let prim = &self.bvh.prims[i as usize];
        let p = origin + d * t_best;
        let s = prim.shape.surface(p);
        // Light the side facing the camera.
        let n = if s.normal.dot(&d) > 0.0 {
            -s.normal
        } else {
            s.normal
        };
        let tex =
            s.st.map(|(a, b)| self.textures[prim.texture as usize].sample(a, b));
        (self.lit(prim.material, n, tex), t_best, prim.id)
    }

    #[inline]
    fn lit(&self, material: u16, n: V3, texture: Option<[f32; 3]>) -> [f32; 3] {
        let m = &self.materials[material as usize];
        let light: f32 = self
            .lights
            .iter()
            .map(|l| l.intensity * n.dot(&l.towards).max(0.0))
            .sum();
        let ambient = if m.ambient { self.ambient } else { 0.0 };
        match texture {
            Some(tex) => {
                let k = at_most_one(m.emission[0] + ambient + light);
                tex.map(|c| c * k)
            }
            None => [0, 1, 2].map(|c| at_most_one(m.emission[c] + m.diffuse[c] * light + ambient)),
        }
    }
}

impl Blade {
    /// The optical depth and a shading factor where the pixel ray `dc` (z = 1) meets the blade.
    #[inline]
    fn hit(&self, dc: V3) -> Option<(f32, f32)> {
        let denom = self.normal.dot(&dc);
        if denom.abs() < 1e-9 {
            return None;
        }
        let t = self.normal.dot(&self.origin) / denom;
        if t <= 0.0 {
            return None;
        }
        let q = dc * t - self.origin;
        let a = q.dot(&self.along) / self.along.norm_squared();
        if !(0.0..=1.0).contains(&a) {
            return None;
        }
        let chord = 1.0 + (self.taper - 1.0) * a;
        let b = q.dot(&self.across) / self.across.norm_squared();
        if b.abs() > 0.5 * chord {
            return None;
        }
        let cos = (denom.abs() / dc.norm()).clamp(0.0, 1.0);
        Some((t, 0.45 + 0.55 * cos))
    }
}

/// The box of pixels outside which no pixel ray meets a blade: around the projections of the
/// blade's corners (a blade is a flat trapezoid, and the projection of a convex polygon in
/// front of the camera is the convex hull of its corners' projections), grown by 2 pixels
/// against rounding; the whole image when a corner is not in front of the camera.
fn blade_pixels(b: &Blade, camera: &Camera) -> PixelBox {
    let k = camera.intrinsics;
    let whole = PixelBox {
        u: 0..k.width,
        v: 0..k.height,
    };
    let (mut u0, mut u1, mut v0, mut v1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for (a, half) in [(0.0f32, 0.5f32), (1.0, 0.5 * b.taper)] {
        for side in [-1.0f32, 1.0] {
            let c = b.origin + b.along * a + b.across * (side * half);
            if c.z <= 1e-3 {
                return whole;
            }
            let u = k.fx * f64::from(c.x / c.z) + k.cx;
            let v = k.fy * f64::from(c.y / c.z) + k.cy;
            (u0, u1, v0, v1) = (u0.min(u), u1.max(u), v0.min(v), v1.max(v));
        }
    }
    let clamp = |x: f64, n: usize| x.clamp(0.0, n as f64) as usize;
    PixelBox {
        u: clamp(u0.floor() - 2.0, k.width)..clamp(u1.ceil() + 3.0, k.width),
        v: clamp(v0.floor() - 2.0, k.height)..clamp(v1.ceil() + 3.0, k.height),
    }
}

/// A box of pixels, ends exclusive.
#[derive(Debug, Clone, PartialEq, Eq)]
struct PixelBox {
    u: std::ops::Range<usize>,
    v: std::ops::Range<usize>,
}

impl PixelBox {
    fn contains(&self, u: usize, v: usize) -> bool {
        self.u.contains(&u) && self.v.contains(&v)
    }
}

impl std::fmt::Debug for PropellerLayer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PropellerLayer")
            .field("area", &self.area)
            .field(
                "blade_pixels",
                &self.hits.iter().filter(|h| h.is_some()).count(),
            )
            .finish()
    }
}

impl PropellerLayer {
    /// What pixel `(u, v)` shows of the blades.
    #[inline]
    fn at(&self, u: usize, v: usize) -> Option<(f32, f32, u8)> {
        if !self.area.contains(u, v) {
            return None;
        }
        let i = (v - self.area.v.start) * self.area.u.len() + (u - self.area.u.start);
        self.hits[i]
    }
}

/// The two blades of each propeller as flat quads in the optical frame.
fn blades(camera: &Camera) -> Vec<Blade> {
    let camera_from_body = camera.body_from_camera().inverse();
    let mut out = Vec::new();
    for (which, p) in camera.propellers.iter().enumerate() {
        let hub = Point3::from(p.hub_in_body);
        for k in 0..2 {
            let a = p.angle_rad + std::f64::consts::PI * k as f64;
            let along = Vector3::new(a.cos(), a.sin(), 0.0);
            // The chord direction, tilted by the blade pitch about the blade's long axis.
            let flat = Vector3::new(-a.sin(), a.cos(), 0.0);
            let across = flat * p.pitch_rad.cos() + Vector3::z() * p.pitch_rad.sin();
            let root = hub + along * (0.04 * p.radius_m);
            let to32 = |v: Vector3<f64>| V3::new(v.x as f32, v.y as f32, v.z as f32);
            let origin = camera_from_body * root;
            let along_c = camera_from_body * (along * (p.radius_m * 0.96));
            let across_c = camera_from_body * (across * p.chord_m[0]);
            let normal = along_c.cross(&across_c).normalize();
            out.push(Blade {
                origin: to32(origin.coords),
                along: to32(along_c),
                across: to32(across_c),
                normal: to32(normal),
                taper: (p.chord_m[1] / p.chord_m[0]) as f32,
                which: which as u8,
            });
        }
    }
    out
}

/// The optical centre and the optical axes (x, y, z) in the world, in f32.
fn basis(world_from_camera: &Isometry3<f64>) -> (V3, V3, V3, V3) {
    let r = world_from_camera.rotation.to_rotation_matrix();
    let r = r.matrix();
    let col = |j: usize| V3::new(r[(0, j)] as f32, r[(1, j)] as f32, r[(2, j)] as f32);
    let t = world_from_camera.translation.vector;
    (
        V3::new(t.x as f32, t.y as f32, t.z as f32),
        col(0),
        col(1),
        col(2),
    )
}

/// `x.min(1.0)`, a NaN included (it gives 1), as one compare-and-select: `f32::min`'s NaN
/// handling costs a second compare and a blend.
#[inline]
fn at_most_one(x: f32) -> f32 {
    if x < 1.0 { x } else { 1.0 }
}

/// A linear colour value plus its noise sample, as 8 bits.
#[inline]
fn quantise(value: f32, noise: f32) -> u8 {
    eight_bits(value + noise)
}

/// A noisy linear colour value (0..1, clamped), rounded to 8 bits:
/// `(value.clamp(0.0, 1.0) * 255.0 + 0.5) as u8`, NaN to 0, in operations the compiler can run
/// four values at a time (a saturating conversion to `u8` it runs one by one):
/// - `max` then `min` is the clamp, except that a NaN becomes 0 instead of staying NaN (which
///   the conversion makes 0 as well);
/// - `y = 255 v + 0.5` is in 0.5..=255.5, where adding and taking away 2²³ rounds it to the
///   nearest integer (ties to even), one less where that is above `y`: its floor, which is
///   what the conversion takes;
/// - that integer plus 2²³ holds it in its low mantissa bits.
///
/// A test compares it with the plain conversion at every f32 from −0.5 to 1.5.
#[inline]
#[allow(clippy::manual_clamp)] // on purpose: a NaN becomes 0 here, where `clamp` keeps it
fn eight_bits(value: f32) -> u8 {
    const TWO_23: f32 = 8_388_608.0;
    let y = value.max(0.0).min(1.0) * 255.0 + 0.5;
    let r = (y + TWO_23) - TWO_23;
    let floor = if r > y { r - 1.0 } else { r };
    (floor + TWO_23).to_bits() as u8
}

/// A finaliser of splitmix64: a well-mixed 64-bit hash.
#[inline]
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// How many samples [`normal_table`] holds: a pixel's three are 16-bit slices of its hash.
const NOISE_SAMPLES: usize = 1 << 16;

/// 65 536 standard normal samples (Box-Muller on a fixed splitmix sequence). A fixed-size
/// array, so that an index masked to 16 bits needs no bounds check.
fn normal_table() -> &'static [f32; NOISE_SAMPLES] {
    static TABLE: OnceLock<Box<[f32; NOISE_SAMPLES]>> = OnceLock::new();
    TABLE.get_or_init(|| {
        let mut out = Vec::with_capacity(NOISE_SAMPLES);
        let mut s = 0u64;
        while out.len() < NOISE_SAMPLES {
            s = mix(s);
            let u1 = ((s >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
            s = mix(s);
            let u2 = ((s >> 11) as f64) / (1u64 << 53) as f64;
            let r = (-2.0 * u1.ln()).sqrt();
            let a = std::f64::consts::TAU * u2;
            out.push((r * a.cos()) as f32);
            out.push((r * a.sin()) as f32);
        }
        match out.into_boxed_slice().try_into() {
            Ok(table) => table,
            Err(_) => unreachable!("the loop pushes exactly {NOISE_SAMPLES} samples"),
        }
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
    use super::{at_most_one, eight_bits, quantise};
    use rayon::prelude::*;

    /// The conversion as written before it was made to run four values at a time.
    fn plain(value: f32) -> u8 {
        (value.clamp(0.0, 1.0) * 255.0 + 0.5) as u8
    }

    #[test]
    fn at_most_one_is_min_of_one_bit_for_bit() {
        // Every 997th bit pattern of all f32s (NaNs and infinities among them), and the edges.
        let edges = [
            1.0f32,
            1.0 - f32::EPSILON / 2.0,
            1.0 + f32::EPSILON,
            0.0,
            -0.0,
            f32::NAN,
        ];
        for v in (0..=u32::MAX).step_by(997).map(f32::from_bits).chain(edges) {
            assert_eq!(at_most_one(v).to_bits(), v.min(1.0).to_bits(), "at {v:e}");
        }
    }

    #[test]
    fn eight_bits_is_the_plain_conversion_at_every_f32_from_minus_half_to_one_and_a_half() {
        // Every bit pattern of [0, 1.5] and of [-0.5, -0], in parallel stretches.
        let (top, bottom) = (1.5f32.to_bits(), (-0.5f32).to_bits());
        let stretches: Vec<(u32, u32)> = (0..=top)
            .step_by(1 << 22)
            .map(|a| (a, (a + (1 << 22) - 1).min(top)))
            .chain(
                (0x8000_0000..=bottom)
                    .step_by(1 << 22)
                    .map(|a| (a, (a + (1 << 22) - 1).min(bottom))),
            )
            .collect();
        let wrong: Vec<u32> = stretches
            .par_iter()
            .flat_map_iter(|&(a, b)| {
                (a..=b).filter(|&bits| {
                    let v = f32::from_bits(bits);
                    eight_bits(v) != plain(v)
                })
            })
            .take_any(5)
            .collect();
        assert!(
            wrong.is_empty(),
            "differ at {:?}",
            wrong.iter().map(|&b| f32::from_bits(b)).collect::<Vec<_>>()
        );
        // Beyond: clamped either way, and what is not a number.
        for v in [
            f32::NAN,
            -f32::NAN,
            f32::from_bits(0x7fc0_1234),
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::MAX,
            f32::MIN,
            -0.5000001,
            1.5000001,
            2.0,
            -3.0,
            1e30,
        ] {
            assert_eq!(eight_bits(v), plain(v), "at {v}");
        }
        assert_eq!(quantise(0.25, 0.5), plain(0.75));
    }
}
