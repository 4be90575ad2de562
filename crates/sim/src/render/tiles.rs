//! Primary visibility by screen tiles: every primary ray of a frame leaves the camera's centre,
//! so instead of descending the BVH once per packet, each primitive is put, once per frame, on
//! the lists of the 8×8-pixel tiles its bounds can cover, and a packet tests only its tile's
//! list.
//!
//! How it works:
//!
//! 1. **Project.** A primitive's bounding box (the BVH's) is taken into the camera frame; its
//!    eight corners' pixel box, widened by [`MARGIN`] pixels, holds every pixel whose ray can
//!    meet the box (the projection of a convex set lies in the hull of its corners' projections
//!    when all of it is in front of the camera). A box that reaches behind the camera covers
//!    the whole image. The nearest corner's depth, less a relative 1e-4, bounds from below the
//!    parameter `t` of any hit (a pixel ray has optical z = 1, so `t` is the optical depth).
//! 2. **Bin.** Primitives are sorted by that bound and dealt to the tiles they cover, so every
//!    tile's list is in order of nearness.
//! 3. **Trace.** A packet walks its tile's list: a primitive is tested on the lanes inside its
//!    pixel box (boxes eight lanes at a time, as in the BVH's leaves, the others lane by lane)
//!    and the walk stops at the first primitive whose bound is beyond every lane's best hit so
//!    far: nothing after it can be nearer.
//!
//! Each lane's hit parameter is the least over the primitives it tests, which include every
//! primitive its ray meets in front of its best, so it is exactly the BVH's (both compute each
//! `t` with the same [`PrimShape::hit_t`](super::scene::PrimShape::hit_t)); where two
//! primitives are hit at exactly the same `t`, the one listed first wins (the BVH's packets
//! have the same freedom).

use super::scene::{PACKET, Packet, Prim, V3, box_reciprocals, test_lanes};
use crate::camera::Intrinsics;

/// Tile side, pixels.
const TILE: usize = 8;

/// Pixels added on every side of a primitive's projected box: far more than the rounding of
/// the f32 ray directions can move a ray (~1e-4 px).
const MARGIN: f64 = 2.0;

/// One primitive on a tile's list.
#[derive(Debug, Clone, Copy)]
struct Entry {
    /// Index into the BVH's primitives.
    prim: u32,
    /// No hit on it has a smaller `t`.
    near: f32,
    /// Its pixel box, inclusive: u from, u to, v from, v to.
    pixels: [u16; 4],
}

/// The frame's tile lists.
#[derive(Debug)]
pub(crate) struct Tiles {
    columns: usize,
    /// Where each tile's list starts in `entries` (one more than there are tiles).
    start: Vec<u32>,
    entries: Vec<Entry>,
}

impl Tiles {
    /// The tile lists of `prims` seen from the camera at `origin` with axes `rx`, `ry`, `rz`
    /// (world frame; the optical x, y and z) through `k`.
    pub(crate) fn build(
        prims: &[Prim],
        (origin, rx, ry, rz): (V3, V3, V3, V3),
        k: &Intrinsics,
    ) -> Self {
        let (w, h) = (k.width, k.height);
        let (columns, rows) = (w.div_ceil(TILE), h.div_ceil(TILE));
        let f64v = |v: V3| [f64::from(v.x), f64::from(v.y), f64::from(v.z)];
        let (o, ax) = (f64v(origin), [f64v(rx), f64v(ry), f64v(rz)]);
        let dot = |a: &[f64; 3], b: &[f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let mut seen: Vec<Entry> = Vec::with_capacity(prims.len());
        for (i, p) in prims.iter().enumerate() {
            let (lo, hi) = p.shape.bounds();
            let (lo, hi) = (f64v(lo), f64v(hi));
            let (mut u_lo, mut u_hi, mut v_lo, mut v_hi) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
            let (mut z_lo, mut z_hi) = (f64::MAX, f64::MIN);
            for c in 0..8 {
                let corner = [
                    if c & 1 == 0 { lo[0] } else { hi[0] } - o[0],
                    if c & 2 == 0 { lo[1] } else { hi[1] } - o[1],
                    if c & 4 == 0 { lo[2] } else { hi[2] } - o[2],
                ];
                let (x, y, z) = (
                    dot(&ax[0], &corner),
                    dot(&ax[1], &corner),
                    dot(&ax[2], &corner),
                );
                z_lo = z_lo.min(z);
                z_hi = z_hi.max(z);
                if z > 0.0 {
                    let (u, v) = (k.cx + k.fx * x / z, k.cy + k.fy * y / z);
                    u_lo = u_lo.min(u);
                    u_hi = u_hi.max(u);
                    v_lo = v_lo.min(v);
                    v_hi = v_hi.max(v);
                }
            }
            if z_hi <= 0.0 {
                continue; // wholly behind the camera
            }
            // Pixel (u, v)'s ray is through the pixel's centre, at (u - cx) / fx.
            let (u_lo, u_hi, v_lo, v_hi) = if z_lo <= 1e-3 {
                (0.0, w as f64 - 1.0, 0.0, h as f64 - 1.0)
            } else {
                (u_lo - MARGIN, u_hi + MARGIN, v_lo - MARGIN, v_hi + MARGIN)
            };
            let clamp = |x: f64, n: usize| x.clamp(0.0, n as f64 - 1.0);
            if u_hi < 0.0 || v_hi < 0.0 || u_lo > w as f64 - 1.0 || v_lo > h as f64 - 1.0 {
                continue; // beside the image
            }
            let near = if z_lo <= 1e-3 {
                0.0
            } else {
                (z_lo * (1.0 - 1e-4)) as f32
            };
            seen.push(Entry {
                prim: i as u32,
                near,
                pixels: [
                    clamp(u_lo.floor(), w) as u16,
                    clamp(u_hi.ceil(), w) as u16,
                    clamp(v_lo.floor(), h) as u16,
                    clamp(v_hi.ceil(), h) as u16,
                ],
            });
        }
        seen.sort_by(|a, b| a.near.total_cmp(&b.near).then(a.prim.cmp(&b.prim)));
        let tiles_of = |e: &Entry| {
            let [u0, u1, v0, v1] = e.pixels.map(usize::from);
            (u0 / TILE..=u1 / TILE, v0 / TILE..=v1 / TILE)
        };
        let mut count = vec![0u32; columns * rows + 1];
        for e in &seen {
            let (us, vs) = tiles_of(e);
            for tv in vs {
                for tu in us.clone() {
                    count[tv * columns + tu + 1] += 1;
                }
            }
        }
        for t in 1..count.len() {
            count[t] += count[t - 1];
        }
        let start = count.clone();
        let mut fill = count;
        let mut entries = vec![
            Entry {
                prim: 0,
                near: 0.0,
                pixels: [0; 4]
            };
            start[start.len() - 1] as usize
        ];
        for e in &seen {
            let (us, vs) = tiles_of(e);
            for tv in vs {
                for tu in us.clone() {
                    let slot = &mut fill[tv * columns + tu];
                    entries[*slot as usize] = *e;
                    *slot += 1;
                }
            }
        }
        Self {
            columns,
            start,
            entries,
        }
    }

    /// The closest hits of a packet of the 4×4 pixels from `(u0, v0)` (lane `i` is pixel
    /// `(u0 + i % 4, v0 + i / 4)`), as [`Bvh::closest_packet`](super::scene::Bvh) gives them.
    pub(crate) fn closest_packet(
        &self,
        prims: &[Prim],
        rays: &mut Packet,
        (u0, v0): (usize, usize),
        t_min: f32,
    ) {
        rays.prim = [u32::MAX; PACKET];
        let tile = (v0 / TILE) * self.columns + u0 / TILE;
        let list = &self.entries[self.start[tile] as usize..self.start[tile + 1] as usize];
        let live = (0..PACKET).fold(0u32, |m, i| m | u32::from(rays.t_best[i] > t_min) << i);
        if live == 0 || list.is_empty() {
            return;
        }
        let (box_inv, wide_lanes) = box_reciprocals(rays);
        let farthest = |t: &[f32; PACKET]| {
            (0..PACKET)
                .filter(|&i| live & (1 << i) != 0)
                .fold(f32::NEG_INFINITY, |m, i| m.max(t[i]))
        };
        let mut far = farthest(&rays.t_best);
        for e in list {
            if e.near >= far {
                break;
            }
            let [pu0, pu1, pv0, pv1] = e.pixels.map(usize::from);
            let mut columns = 0u32;
            for c in 0..4 {
                if (pu0..=pu1).contains(&(u0 + c)) {
                    columns |= 1 << c;
                }
            }
            let mut lanes = 0u32;
            for r in 0..4 {
                if (pv0..=pv1).contains(&(v0 + r)) {
                    lanes |= columns << (4 * r);
                }
            }
            lanes &= live;
            if lanes == 0 {
                continue;
            }
            let shape = &prims[e.prim as usize].shape;
            let before = rays.prim;
            test_lanes(shape, e.prim, lanes, rays, (&box_inv, wide_lanes), t_min);
            if rays.prim != before {
                far = farthest(&rays.t_best);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::scene::PrimShape;
    use crate::render::scene::tests::{arb_prim, v};
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(100))]

        /// Every pixel's hit through the tile lists is the least `t` over all primitives,
        /// bit for bit, in random soups of primitives seen from random places and directions
        /// (so some straddle or lie behind the camera, or beside the image), on an image whose
        /// sides are no multiple of a tile or a packet.
        #[test]
        fn tile_lists_find_the_brute_force_hits(
            shapes in prop::collection::vec(arb_prim(), 1..40),
            eye in prop::array::uniform3(-8.0f32..8.0),
            yaw in -3.2f32..3.2,
            pitch in -1.5f32..1.5,
        ) {
            // A room around everything, the camera inside: every ray ends on a wall, so the
            // walks stop early, and one primitive always reaches behind the camera.
            let room = PrimShape::Box { min: V3::repeat(-9.0), max: V3::repeat(9.0) };
            let prims: Vec<Prim> = shapes
                .iter()
                .chain([&room])
                .enumerate()
                .map(|(i, s)| Prim { shape: *s, material: 0, id: i as u32, texture: 0 })
                .collect();
            let o = v(eye);
            let rz = V3::new(yaw.cos() * pitch.cos(), yaw.sin() * pitch.cos(), -pitch.sin());
            let rx = V3::new(-yaw.sin(), yaw.cos(), 0.0);
            let ry = rz.cross(&rx);
            let k = Intrinsics { width: 37, height: 29, fx: 20.0, fy: 20.0, cx: 18.5, cy: 14.5, ..Intrinsics::default() };
            let tiles = Tiles::build(&prims, (o, rx, ry, rz), &k);
            for v0 in (0..k.height).step_by(4) {
                for u0 in (0..k.width).step_by(4) {
                    let mut rays = Packet { origin: o, dir: [rz; PACKET], t_best: [f32::NEG_INFINITY; PACKET], prim: [u32::MAX; PACKET] };
                    for i in 0..PACKET {
                        let (u, vv) = (u0 + i % 4, v0 + i / 4);
                        if u < k.width && vv < k.height {
                            let x = ((u as f64 - k.cx) / k.fx) as f32;
                            let y = ((vv as f64 - k.cy) / k.fy) as f32;
                            rays.dir[i] = rx * x + ry * y + rz;
                            rays.t_best[i] = f32::INFINITY;
                        }
                    }
                    tiles.closest_packet(&prims, &mut rays, (u0, v0), 1e-4);
                    for i in 0..PACKET {
                        if rays.t_best[i] == f32::NEG_INFINITY {
                            prop_assert_eq!(rays.prim[i], u32::MAX);
                            continue;
                        }
                        let brute = prims
                            .iter()
                            .filter_map(|p| p.shape.hit_t(o, rays.dir[i], 1e-4, f32::INFINITY))
                            .min_by(f32::total_cmp);
                        match brute {
                            None => prop_assert_eq!(rays.prim[i], u32::MAX, "lane {} of {:?}", i, (u0, v0)),
                            Some(t) => {
                                prop_assert_eq!(rays.t_best[i].to_bits(), t.to_bits(), "lane {} of {:?}", i, (u0, v0));
                                let p = &prims[rays.prim[i] as usize];
                                prop_assert_eq!(p.shape.hit_t(o, rays.dir[i], 1e-4, f32::INFINITY), Some(t));
                            }
                        }
                    }
                }
            }
        }
    }
}
