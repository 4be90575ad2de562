//! The render scene: the world's surfaces as f32 primitives (axis-aligned boxes, axis-aligned
//! cylinders, z-rotated slabs, z-rotated clipped ellipsoids) behind a bounding-volume
//! hierarchy.
//!
//! BVH: binned surface-area heuristic (32 bins on each of the three axes, the cheapest split),
//! leaves of at most 2 primitives, nodes flattened depth-first so the left child follows its
//! parent. Closest-hit traversal tests both children, descends the nearer first and skips
//! pending nodes whose entry lies beyond the best hit. Build O(n log n); a ray costs O(log n) node tests on this sparse scene.
//! Packets of 16 rays from one origin ([`Bvh::closest_packet`]) descend together, a node's
//! box tested against all their lanes at once (`wide`'s `f32x8`: SSE2 on baseline x86-64,
//! NEON on aarch64, no `unsafe` here), each lane keeping its own best hit. In a leaf, an
//! axis-aligned box (most of what a bed view's rays meet: trays, earth, posts) is tested
//! against eight lanes per operation too, with exactly the single-ray test's arithmetic.
//!
//! Every intersection is analytic; `hit_t` returns the ray parameter of the entry point with
//! `t > t_min`. Ray origins and directions need not be normalised.

use nalgebra::Vector3;
use wide::f32x8;

pub(crate) type V3 = Vector3<f32>;

/// A primitive's shape in world coordinates.
#[derive(Debug, Clone, Copy)]
pub(crate) enum PrimShape {
    /// An axis-aligned box.
    Box { min: V3, max: V3 },
    /// A cylinder along axis `axis` (1 = y, 2 = z) with radial centre `(c0, c1)` on the
    /// other two axes (in ascending axis order), radius `r`, spanning `lo..hi` on the axis.
    Cylinder {
        axis: u8,
        c0: f32,
        c1: f32,
        r: f32,
        lo: f32,
        hi: f32,
    },
    /// A box of half extents `half` centred at `center`, rotated about z by (cos, sin).
    Slab {
        center: V3,
        cos: f32,
        sin: f32,
        half: V3,
    },
    /// An ellipsoid (local semi-axes `1 / inv_semi`) centred at `center`, rotated about z;
    /// `clip` +1 keeps local y >= 0, -1 keeps y <= 0, 0 keeps all.
    Ellipsoid {
        center: V3,
        cos: f32,
        sin: f32,
        inv_semi: V3,
        clip: f32,
    },
}

/// A surface of the scene.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Prim {
    pub shape: PrimShape,
    /// Index into the scene's material table.
    pub material: u16,
    /// The encoded [`super::Hit`].
    pub id: u32,
    /// Leaf texture variant, for slabs.
    pub texture: u16,
}

/// Where a ray meets a primitive's surface.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Surface {
    /// Outward unit normal, world frame.
    pub normal: V3,
    /// Texture coordinates (slabs only): s left-to-right, t top-to-bottom as seen on the face.
    pub st: Option<(f32, f32)>,
}

#[inline]
fn to_local(p: V3, center: V3, cos: f32, sin: f32) -> V3 {
    let d = p - center;
    V3::new(cos * d.x + sin * d.y, -sin * d.x + cos * d.y, d.z)
}

#[inline]
fn dir_to_local(d: V3, cos: f32, sin: f32) -> V3 {
    V3::new(cos * d.x + sin * d.y, -sin * d.x + cos * d.y, d.z)
}

#[inline]
fn dir_to_world(d: V3, cos: f32, sin: f32) -> V3 {
    V3::new(cos * d.x - sin * d.y, sin * d.x + cos * d.y, d.z)
}

/// Entry parameter of a ray into an axis-aligned box, if it enters beyond `t_min` and before
/// `t_max` (a ray starting inside reports its exit).
#[inline]
fn box_t(o: V3, d: V3, min: V3, max: V3, t_min: f32, t_max: f32) -> Option<f32> {
    let mut t0 = f32::NEG_INFINITY;
    let mut t1 = f32::INFINITY;
    for i in 0..3 {
        if d[i] == 0.0 {
            if o[i] < min[i] || o[i] > max[i] {
                return None;
            }
            continue;
        }
        let inv = 1.0 / d[i];
        let (a, b) = ((min[i] - o[i]) * inv, (max[i] - o[i]) * inv);
        t0 = t0.max(a.min(b));
        t1 = t1.min(a.max(b));
    }
    first_crossing(t0, t1, t_min, t_max)
}

/// The first boundary crossing in `(t_min, t_max)` of a ray inside a convex solid over
/// `[t0, t1]`: the entry, or the exit for a ray that starts inside.
#[inline]
fn first_crossing(t0: f32, t1: f32, t_min: f32, t_max: f32) -> Option<f32> {
    if t0 > t1 {
        return None;
    }
    let t = if t0 > t_min { t0 } else { t1 };
    (t > t_min && t < t_max).then_some(t)
}

/// The outward normal of an axis-aligned box at a surface point: the nearest face's.
/// The faces are taken in the order −x, +x, −y, +y, −z, +z, and a face wins only when it is
/// strictly nearer than those before it (0 where no distance is below infinity), by selects
/// rather than branches.
#[inline]
fn box_normal(p: V3, min: V3, max: V3) -> V3 {
    const NORMALS: [V3; 7] = [
        V3::new(-1.0, 0.0, 0.0),
        V3::new(1.0, 0.0, 0.0),
        V3::new(0.0, -1.0, 0.0),
        V3::new(0.0, 1.0, 0.0),
        V3::new(0.0, 0.0, -1.0),
        V3::new(0.0, 0.0, 1.0),
        V3::new(0.0, 0.0, 0.0),
    ];
    let mut best = f32::INFINITY;
    let mut face = 6;
    for i in 0..3 {
        for (j, plane) in [(2 * i, min[i]), (2 * i + 1, max[i])] {
            let e = (p[i] - plane).abs();
            let nearer = e < best;
            best = if nearer { e } else { best };
            face = if nearer { j } else { face };
        }
    }
    NORMALS[face]
}

impl PrimShape {
    /// The bounding box.
    pub fn bounds(&self) -> (V3, V3) {
        match *self {
            PrimShape::Box { min, max } => (min, max),
            PrimShape::Cylinder {
                axis,
                c0,
                c1,
                r,
                lo,
                hi,
            } => {
                let (min, max) = if axis == 1 {
                    (V3::new(c0 - r, lo, c1 - r), V3::new(c0 + r, hi, c1 + r))
                } else {
                    (V3::new(c0 - r, c1 - r, lo), V3::new(c0 + r, c1 + r, hi))
                };
                (min, max)
            }
            PrimShape::Slab {
                center,
                cos,
                sin,
                half,
            } => rotated_bounds(center, cos, sin, half),
            PrimShape::Ellipsoid {
                center,
                cos,
                sin,
                inv_semi,
                ..
            } => {
                let semi = V3::new(1.0 / inv_semi.x, 1.0 / inv_semi.y, 1.0 / inv_semi.z);
                rotated_bounds(center, cos, sin, semi)
            }
        }
    }

    /// The entry parameter of the ray `o + t d` in `(t_min, t_max)`, if any.
    #[inline]
    pub fn hit_t(&self, o: V3, d: V3, t_min: f32, t_max: f32) -> Option<f32> {
        match *self {
            PrimShape::Box { min, max } => box_t(o, d, min, max, t_min, t_max),
            PrimShape::Slab {
                center,
                cos,
                sin,
                half,
            } => {
                let lo = to_local(o, center, cos, sin);
                let ld = dir_to_local(d, cos, sin);
                box_t(lo, ld, -half, half, t_min, t_max)
            }
            PrimShape::Cylinder {
                axis,
                c0,
                c1,
                r,
                lo,
                hi,
            } => {
                let (a, (o0, o1), (d0, d1)) = if axis == 1 {
                    (1, (o.x - c0, o.z - c1), (d.x, d.z))
                } else {
                    (2, (o.x - c0, o.y - c1), (d.x, d.y))
                };
                // Radial slab: (o0 + t d0)^2 + (o1 + t d1)^2 <= r^2.
                let qa = d0 * d0 + d1 * d1;
                let qb = o0 * d0 + o1 * d1;
                let qc = o0 * o0 + o1 * o1 - r * r;
                let (mut t0, mut t1) = if qa == 0.0 {
                    if qc > 0.0 {
                        return None;
                    }
                    (f32::NEG_INFINITY, f32::INFINITY)
                } else {
                    let disc = qb * qb - qa * qc;
                    if disc < 0.0 {
                        return None;
                    }
                    let s = disc.sqrt();
                    ((-qb - s) / qa, (-qb + s) / qa)
                };
                // Axial slab.
                if d[a] == 0.0 {
                    if o[a] < lo || o[a] > hi {
                        return None;
                    }
                } else {
                    let inv = 1.0 / d[a];
                    let (p, q) = ((lo - o[a]) * inv, (hi - o[a]) * inv);
                    t0 = t0.max(p.min(q));
                    t1 = t1.min(p.max(q));
                }
                first_crossing(t0, t1, t_min, t_max)
            }
            PrimShape::Ellipsoid {
                center,
                cos,
                sin,
                inv_semi,
                clip,
            } => {
                let lo = to_local(o, center, cos, sin).component_mul(&inv_semi);
                let ld = dir_to_local(d, cos, sin).component_mul(&inv_semi);
                let qa = ld.dot(&ld);
                let qb = lo.dot(&ld);
                let qc = lo.dot(&lo) - 1.0;
                let disc = qb * qb - qa * qc;
                if disc < 0.0 {
                    return None;
                }
                let s = disc.sqrt();
                let (mut t0, mut t1) = ((-qb - s) / qa, (-qb + s) / qa);
                if clip != 0.0 {
                    // Keep clip * y >= 0 along the ray.
                    let (oy, dy) = (clip * lo.y, clip * ld.y);
                    if dy == 0.0 {
                        if oy < 0.0 {
                            return None;
                        }
                    } else {
                        let tp = -oy / dy;
                        if dy > 0.0 {
                            t0 = t0.max(tp);
                        } else {
                            t1 = t1.min(tp);
                        }
                    }
                }
                first_crossing(t0, t1, t_min, t_max)
            }
        }
    }

    /// The surface at the hit point `p` of a ray with direction `d`.
    #[inline(always)]
    pub fn surface(&self, p: V3) -> Surface {
        match *self {
            PrimShape::Box { min, max } => Surface {
                normal: box_normal(p, min, max),
                st: None,
            },
            PrimShape::Cylinder {
                axis,
                c0,
                c1,
                r,
                lo,
                hi,
            } => {
                let along = if axis == 1 { p.y } else { p.z };
                let eps = 1e-4 * r.max(1.0);
                let mut n = V3::zeros();
                let radial = if axis == 1 {
                    V3::new(p.x - c0, 0.0, p.z - c1)
                } else {
                    V3::new(p.x - c0, p.y - c1, 0.0)
                };
                if (along - lo).abs() < eps && radial.norm() < r * (1.0 - 1e-3) {
                    n[axis as usize] = -1.0;
                } else if (along - hi).abs() < eps && radial.norm() < r * (1.0 - 1e-3) {
                    n[axis as usize] = 1.0;
                } else {
                    n = radial / radial.norm().max(1e-12);
                }
                Surface {
                    normal: n,
                    st: None,
                }
            }
            PrimShape::Slab {
                center,
                cos,
                sin,
                half,
            } => {
                let l = to_local(p, center, cos, sin);
                let ln = box_normal(l, -half, half);
                // Texture on the two big faces (local +-y); the card's edges are plain.
                let st = (ln.y != 0.0).then(|| {
                    let s = (l.x / (2.0 * half.x)) * ln.y + 0.5;
                    let t = 0.5 - l.z / (2.0 * half.z);
                    (s, t)
                });
                Surface {
                    normal: dir_to_world(ln, cos, sin),
                    st,
                }
            }
            PrimShape::Ellipsoid {
                center,
                cos,
                sin,
                inv_semi,
                clip,
            } => {
                let l = to_local(p, center, cos, sin);
                let g = l.component_mul(&inv_semi).component_mul(&inv_semi);
                // On the flat face of a half body the normal is the clip plane's.
                let on_cut = clip != 0.0 && (l.y * inv_semi.y).abs() < 1e-4;
                let ln = if on_cut { V3::new(0.0, -clip, 0.0) } else { g };
                let n = dir_to_world(ln, cos, sin);
                Surface {
                    normal: n / n.norm().max(1e-12),
                    st: None,
                }
            }
        }
    }
}

fn rotated_bounds(center: V3, cos: f32, sin: f32, half: V3) -> (V3, V3) {
    let ex = (cos * half.x).abs() + (sin * half.y).abs();
    let ey = (sin * half.x).abs() + (cos * half.y).abs();
    let e = V3::new(ex, ey, half.z);
    (center - e, center + e)
}

/// A flattened BVH node: a leaf holds `count > 0` primitives from `first`; an inner node has
/// its left child at the next index and its right child at `first`.
#[derive(Debug, Clone, Copy)]
struct Node {
    min: [f32; 3],
    max: [f32; 3],
    first: u32,
    count: u32,
}

/// Primitives behind a BVH.
#[derive(Debug, Clone)]
pub(crate) struct Bvh {
    nodes: Vec<Node>,
    /// Primitives in leaf order.
    pub prims: Vec<Prim>,
}

const BINS: usize = 32;
const LEAF_MAX: usize = 2;

fn area(min: V3, max: V3) -> f32 {
    let e = (max - min).sup(&V3::zeros());
    2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
}

impl Bvh {
    /// Builds the hierarchy.
    pub fn build(prims: Vec<Prim>) -> Self {
        let bounds: Vec<(V3, V3)> = prims.iter().map(|p| p.shape.bounds()).collect();
        let mut order: Vec<usize> = (0..prims.len()).collect();
        let mut nodes = Vec::with_capacity(2 * prims.len().max(1));
        if !prims.is_empty() {
            Self::build_node(&bounds, &mut order, 0, &mut nodes);
        }
        let prims = order.iter().map(|&i| prims[i]).collect();
        Self { nodes, prims }
    }

    fn build_node(bounds: &[(V3, V3)], order: &mut [usize], offset: usize, nodes: &mut Vec<Node>) {
        let (mut min, mut max) = (V3::repeat(f32::INFINITY), V3::repeat(f32::NEG_INFINITY));
        let (mut cmin, mut cmax) = (min, max);
        for &i in order.iter() {
            let (a, b) = bounds[i];
            min = min.inf(&a);
            max = max.sup(&b);
            let c = (a + b) * 0.5;
            cmin = cmin.inf(&c);
            cmax = cmax.sup(&c);
        }
        let me = nodes.len();
        nodes.push(Node {
            min: [min.x, min.y, min.z],
            max: [max.x, max.y, max.z],
            first: offset as u32,
            count: order.len() as u32,
        });
        if order.len() <= LEAF_MAX {
            return;
        }
        let ext = cmax - cmin;
        // The best binned-SAH split over all three axes.
        let mut best = (f32::INFINITY, 0usize, 0usize); // cost, axis, split bin
        for axis in 0..3 {
            if ext[axis] <= 0.0 {
                continue;
            }
            let bin_of = |i: usize| {
                let c = (bounds[i].0[axis] + bounds[i].1[axis]) * 0.5;
                (((c - cmin[axis]) / ext[axis] * BINS as f32) as usize).min(BINS - 1)
            };
            let mut bin_count = [0usize; BINS];
            let mut bin_box = [(V3::repeat(f32::INFINITY), V3::repeat(f32::NEG_INFINITY)); BINS];
            for &i in order.iter() {
                let b = bin_of(i);
                bin_count[b] += 1;
                bin_box[b].0 = bin_box[b].0.inf(&bounds[i].0);
                bin_box[b].1 = bin_box[b].1.sup(&bounds[i].1);
            }
            for split in 1..BINS {
                let side = |range: std::ops::Range<usize>| {
                    let mut n = 0;
                    let (mut a, mut b) = (V3::repeat(f32::INFINITY), V3::repeat(f32::NEG_INFINITY));
                    for k in range {
                        n += bin_count[k];
                        a = a.inf(&bin_box[k].0);
                        b = b.sup(&bin_box[k].1);
                    }
                    if n == 0 { 0.0 } else { n as f32 * area(a, b) }
                };
                let cost = side(0..split) + side(split..BINS);
                if cost < best.0 {
                    best = (cost, axis, split);
                }
            }
        }
        if !best.0.is_finite() {
            return; // coincident centroids: keep a (slightly larger) leaf
        }
        let leaf_cost = order.len() as f32 * area(min, max);
        if best.0 >= leaf_cost && order.len() <= 2 * LEAF_MAX {
            return;
        }
        let axis = best.1;
        let bin_of = |i: usize| {
            let c = (bounds[i].0[axis] + bounds[i].1[axis]) * 0.5;
            (((c - cmin[axis]) / ext[axis] * BINS as f32) as usize).min(BINS - 1)
        };
        order.sort_by_key(|&i| bin_of(i));
        let mut mid = order.partition_point(|&i| bin_of(i) < best.2);
        if mid == 0 || mid == order.len() {
            mid = order.len() / 2;
        }
        let (left, right) = order.split_at_mut(mid);
        Self::build_node(bounds, left, offset, nodes);
        let right_index = nodes.len();
        Self::build_node(bounds, right, offset + mid, nodes);
        nodes[me].first = right_index as u32;
        nodes[me].count = 0;
    }

    /// The closest primitive hit by `o + t d` with `t_min < t < t_max`: (t, primitive index).
    ///
    /// Both children of an inner node are tested at once; the nearer is descended first and
    /// the farther kept with its entry distance, so it is skipped if a closer hit turns up.
    #[inline]
    pub fn closest(&self, o: V3, d: V3, t_min: f32, t_max: f32) -> Option<(f32, u32)> {
        if self.nodes.is_empty() {
            return None;
        }
        let inv = [1.0 / nonzero(d.x), 1.0 / nonzero(d.y), 1.0 / nonzero(d.z)];
        let oi = [o.x * inv[0], o.y * inv[1], o.z * inv[2]];
        let mut best: Option<(f32, u32)> = None;
        let mut t_best = t_max;
        let mut stack = [(0u32, 0f32); 64];
        let mut sp = 0;
        let root = &self.nodes[0];
        let mut current = match slab(&oi, &inv, root, t_min, t_best) {
            Some(_) => 0u32,
            None => return None,
        };
        loop {
            let node = &self.nodes[current as usize];
            if node.count > 0 {
                let first = node.first as usize;
                for (k, p) in self.prims[first..first + node.count as usize]
                    .iter()
                    .enumerate()
                {
                    if let Some(t) = p.shape.hit_t(o, d, t_min, t_best) {
                        t_best = t;
                        best = Some((t, (first + k) as u32));
                    }
                }
            } else {
                let (left, right) = (current + 1, node.first);
                let (l, r) = (&self.nodes[left as usize], &self.nodes[right as usize]);
                let tl = slab(&oi, &inv, l, t_min, t_best);
                let tr = slab(&oi, &inv, r, t_min, t_best);
                match (tl, tr) {
                    (Some(a), Some(b)) => {
                        let (near, far, tf) = if a <= b {
                            (left, right, b)
                        } else {
                            (right, left, a)
                        };
                        if sp < stack.len() {
                            stack[sp] = (far, tf);
                            sp += 1;
                        }
                        current = near;
                        continue;
                    }
                    (Some(_), None) => {
                        current = left;
                        continue;
                    }
                    (None, Some(_)) => {
                        current = right;
                        continue;
                    }
                    (None, None) => {}
                }
            }
            // Pop the nearest pending node that can still hold a closer hit.
            loop {
                if sp == 0 {
                    return best;
                }
                sp -= 1;
                let (n, t) = stack[sp];
                if t < t_best {
                    current = n;
                    break;
                }
            }
        }
    }
}

/// Rays in a packet: a 4×4 block of pixels.
pub(crate) const PACKET: usize = 16;

/// A packet of rays from one origin (the camera's centre), for [`Bvh::closest_packet`].
#[derive(Debug, Clone)]
pub(crate) struct Packet {
    /// Their common origin.
    pub origin: V3,
    /// Directions, one per lane.
    pub dir: [V3; PACKET],
    /// Per lane: in, the far limit (`-inf` or anything `<= t_min` for a lane that is not
    /// traced); out, the closest hit's parameter where [`Packet::prim`] holds one.
    pub t_best: [f32; PACKET],
    /// Per lane, out: the closest primitive's index, or `u32::MAX` for none.
    pub prim: [u32; PACKET],
}

impl Bvh {
    /// [`Bvh::closest`] for the 16 rays of a packet at once: every lane gets the same `t` as
    /// the single-ray traversal, and the same primitive but where two primitives are hit at
    /// exactly the same `t` (then the first one met wins, and the order of meeting differs).
    ///
    /// The packet descends the hierarchy together: a node's box is tested against all live
    /// lanes at once (in SIMD-shaped loops over the lanes), it is entered when any lane meets
    /// it within its best hit so far, and the nearer child (along the packet's first ray) is
    /// entered first. Primary rays of a 4×4 pixel block take nearly the same path, so one
    /// traversal decision serves 16 rays.
    pub fn closest_packet(&self, rays: &mut Packet, t_min: f32) {
        rays.prim = [u32::MAX; PACKET];
        if self.nodes.is_empty() {
            return;
        }
        let o = rays.origin;
        let mut inv = [[[0f32; 8]; 2]; 3];
        let mut oi = [[[0f32; 8]; 2]; 3];
        for (i, d) in rays.dir.iter().enumerate() {
            for a in 0..3 {
                inv[a][i / 8][i % 8] = 1.0 / nonzero(d[a]);
                oi[a][i / 8][i % 8] = o[a] * inv[a][i / 8][i % 8];
            }
        }
        let inv = inv.map(|h| h.map(f32x8::from));
        let oi = oi.map(|h| h.map(f32x8::from));
        let (box_inv, wide_lanes) = box_reciprocals(rays);
        let lanes_of = |t: &[f32; PACKET]| {
            std::array::from_fn::<f32x8, 2, _>(|h| {
                f32x8::from(std::array::from_fn(|i| t[8 * h + i]))
            })
        };
        let mut t_lanes = lanes_of(&rays.t_best);
        let d0 = rays.dir[0];
        let mut stack = [0u32; 64];
        let mut sp = 1;
        while sp > 0 {
            sp -= 1;
            let current = stack[sp];
            let node = &self.nodes[current as usize];
            let met = slab_packet(&oi, &inv, node, t_min, &t_lanes);
            if met == 0 {
                continue;
            }
            if node.count > 0 {
                let first = node.first as usize;
                for (k, p) in self.prims[first..first + node.count as usize]
                    .iter()
                    .enumerate()
                {
                    let index = (first + k) as u32;
                    test_lanes(&p.shape, index, met, rays, (&box_inv, wide_lanes), t_min);
                }
                t_lanes = lanes_of(&rays.t_best);
                continue;
            }
            let (left, right) = (current + 1, node.first);
            // The nearer child along the first ray, on the axis that separates them most.
            let (l, r) = (&self.nodes[left as usize], &self.nodes[right as usize]);
            let mut axis = 0;
            let mut gap = -1.0f32;
            for a in 0..3 {
                let g = ((r.min[a] + r.max[a]) - (l.min[a] + l.max[a])).abs();
                if g > gap {
                    gap = g;
                    axis = a;
                }
            }
            let left_first =
                ((l.min[axis] + l.max[axis]) <= (r.min[axis] + r.max[axis])) == (d0[axis] >= 0.0);
            let (near, far) = if left_first {
                (left, right)
            } else {
                (right, left)
            };
            if sp + 2 <= stack.len() {
                stack[sp] = far;
                stack[sp + 1] = near;
                sp += 2;
            }
        }
    }
}

/// The lanes (bits) whose rays meet a node's box within `[t_min, t_best]`: [`slab`] for
/// every lane, eight lanes per SIMD operation. `fast_min` / `fast_max` are `a < b ? a : b` and
/// `a > b ? a : b`, the same as [`fmin`] / [`fmax`], so each lane's answer is [`slab`]'s.
#[inline(always)]
fn slab_packet(
    oi: &[[f32x8; 2]; 3],
    inv: &[[f32x8; 2]; 3],
    node: &Node,
    t_min: f32,
    t_best: &[f32x8; 2],
) -> u32 {
    let (min, max) = (&node.min, &node.max);
    let splat = |v: f32| f32x8::splat(v);
    let mut met = 0u32;
    for h in 0..2 {
        let x0 = splat(min[0]) * inv[0][h] - oi[0][h];
        let x1 = splat(max[0]) * inv[0][h] - oi[0][h];
        let y0 = splat(min[1]) * inv[1][h] - oi[1][h];
        let y1 = splat(max[1]) * inv[1][h] - oi[1][h];
        let z0 = splat(min[2]) * inv[2][h] - oi[2][h];
        let z1 = splat(max[2]) * inv[2][h] - oi[2][h];
        let t0 = x0
            .fast_min(x1)
            .fast_max(y0.fast_min(y1))
            .fast_max(z0.fast_min(z1).fast_max(splat(t_min)));
        let t1 = x0
            .fast_max(x1)
            .fast_min(y0.fast_max(y1))
            .fast_min(z0.fast_max(z1).fast_min(t_best[h]));
        met |= t0.simd_le(t1).to_bitmask() << (8 * h);
    }
    met
}

/// Tests the primitive `shape` (index `index`) on the `lanes` of a packet, keeping each lane's
/// nearest hit: a box or a slab eight lanes at a time on the lanes [`box_reciprocals`] allows
/// ([`box_packet`], [`turned_box_packet`]), everything else lane by lane with
/// [`PrimShape::hit_t`].
#[inline(always)]
pub(crate) fn test_lanes(
    shape: &PrimShape,
    index: u32,
    mut lanes: u32,
    rays: &mut Packet,
    (box_inv, wide_lanes): (&[[f32x8; 2]; 3], u32),
    t_min: f32,
) {
    let o = rays.origin;
    match *shape {
        PrimShape::Box { min, max } => {
            let wide = lanes & wide_lanes;
            if wide != 0 {
                box_packet(o, box_inv, min, max, t_min, wide, rays, index);
            }
            lanes &= !wide_lanes;
        }
        PrimShape::Slab {
            center,
            cos,
            sin,
            half,
        } => {
            let wide = lanes & wide_lanes;
            if wide != 0 {
                let left = turned_box_packet(
                    (center, cos, sin, half),
                    &[box_inv[2][0], box_inv[2][1]],
                    t_min,
                    wide,
                    rays,
                    index,
                );
                lanes = (lanes & !wide) | left;
            }
        }
        _ => {}
    }
    while lanes != 0 {
        let i = lanes.trailing_zeros() as usize;
        lanes &= lanes - 1;
        if let Some(t) = shape.hit_t(o, rays.dir[i], t_min, rays.t_best[i]) {
            rays.t_best[i] = t;
            rays.prim[i] = index;
        }
    }
}

/// For the boxes of a packet: the exact reciprocals of [`box_t`]'s directions, and the lanes
/// whose three are finite and nonzero (all primary rays, in practice), which take
/// [`box_packet`].
#[inline]
pub(crate) fn box_reciprocals(rays: &Packet) -> ([[f32x8; 2]; 3], u32) {
    // Axis `a` of the eight directions of half `h`. Division and comparison are exact in every
    // lane, as `1.0 / d[a]` and `d[a].abs() >= 1e-30` are alone.
    let d: [[f32x8; 2]; 3] = std::array::from_fn(|a| {
        std::array::from_fn(|h| {
            f32x8::from(std::array::from_fn::<f32, 8, _>(|i| rays.dir[8 * h + i][a]))
        })
    });
    let inv = d.map(|halves| halves.map(|d| f32x8::splat(1.0) / d));
    let wide = (0..2).fold(0u32, |wide, h| {
        let finite = d.iter().fold(0xff, |m, axis| {
            m & axis[h].abs().simd_ge(f32x8::splat(1e-30)).to_bitmask()
        });
        wide | finite << (8 * h)
    });
    (inv, wide)
}

/// [`box_t`] for the `lanes` of a packet, eight per SIMD operation, updating each lane's best
/// hit. Each lane's answer is `box_t`'s: the same products of the same differences and
/// reciprocals, and min / max are exact; a lane's reciprocals must be finite (its direction has
/// no zero component, where `box_t` skips the axis), so no NaN arises and `fast_min` /
/// `fast_max` agree with `f32::min` / `max` (up to the sign of a zero, which no comparison with
/// `t_min > 0` can tell).
#[inline(always)]
#[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
pub(crate) fn box_packet(
    o: V3,
    inv: &[[f32x8; 2]; 3],
    min: V3,
    max: V3,
    t_min: f32,
    lanes: u32,
    rays: &mut Packet,
    prim: u32,
) {
    let splat = f32x8::splat;
    for h in 0..2 {
        let half = (lanes >> (8 * h)) & 0xff;
        if half == 0 {
            continue;
        }
        let mut t0 = splat(f32::NEG_INFINITY);
        let mut t1 = splat(f32::INFINITY);
        for a in 0..3 {
            let p = splat(min[a] - o[a]) * inv[a][h];
            let q = splat(max[a] - o[a]) * inv[a][h];
            t0 = t0.fast_max(p.fast_min(q));
            t1 = t1.fast_min(p.fast_max(q));
        }
        keep_nearest(t0, t1, t_min, half, h, rays, prim);
    }
}

/// [`first_crossing`] of the eight lanes of half `h` of a packet whose rays are inside a convex
/// solid over `[t0, t1]`, and each hit in `half` (bits) nearer than the lane's best kept.
#[inline(always)]
fn keep_nearest(
    t0: f32x8,
    t1: f32x8,
    t_min: f32,
    half: u32,
    h: usize,
    rays: &mut Packet,
    prim: u32,
) {
    let best = f32x8::from(std::array::from_fn::<f32, 8, _>(|i| rays.t_best[8 * h + i]));
    let tm = f32x8::splat(t_min);
    // first_crossing: the entry, or the exit from inside.
    let t = t0.simd_gt(tm).select(t0, t1);
    let hit = t0.simd_le(t1) & t.simd_gt(tm) & t.simd_lt(best);
    let mut won = hit.to_bitmask() & half;
    if won == 0 {
        return;
    }
    let t = t.to_array();
    while won != 0 {
        let i = won.trailing_zeros() as usize;
        won &= won - 1;
        rays.t_best[8 * h + i] = t[i];
        rays.prim[8 * h + i] = prim;
    }
}

/// [`PrimShape::hit_t`] of a [`PrimShape::Slab`] (a box turned about z) for the `lanes` of a
/// packet, eight per SIMD operation, updating each lane's best hit; returns the lanes it left
/// to the caller's lane-by-lane test. Each lane's answer is `hit_t`'s: the origin taken into
/// the slab's frame once (it is every lane's), each direction by the same products and sums,
/// then [`box_t`]'s products of the same differences and reciprocals (the direction's z is
/// unturned, so its reciprocal is the packet's). A lane whose turned x or y is below 10⁻³⁰ in
/// size (where `box_t` may skip the axis, or its reciprocal overflow) is left; for the others
/// the reciprocals are finite, no NaN arises, and `fast_min` / `fast_max` agree with `f32::min`
/// / `max` as in [`box_packet`].
#[inline(always)]
#[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
pub(crate) fn turned_box_packet(
    (center, cos, sin, half): (V3, f32, f32, V3),
    inv_z: &[f32x8; 2],
    t_min: f32,
    lanes: u32,
    rays: &mut Packet,
    prim: u32,
) -> u32 {
    let splat = f32x8::splat;
    let lo = to_local(rays.origin, center, cos, sin);
    let (min, max) = (-half, half);
    let mut left = 0u32;
    for h in 0..2 {
        let part = (lanes >> (8 * h)) & 0xff;
        if part == 0 {
            continue;
        }
        let dx = f32x8::from(std::array::from_fn::<f32, 8, _>(|i| rays.dir[8 * h + i].x));
        let dy = f32x8::from(std::array::from_fn::<f32, 8, _>(|i| rays.dir[8 * h + i].y));
        // dir_to_local: (cos dx + sin dy, −sin dx + cos dy, dz).
        let lx = splat(cos) * dx + splat(sin) * dy;
        let ly = splat(-sin) * dx + splat(cos) * dy;
        let tiny = splat(1e-30);
        let usable = (lx.abs().simd_ge(tiny) & ly.abs().simd_ge(tiny)).to_bitmask() & part;
        left |= (part & !usable) << (8 * h);
        if usable == 0 {
            continue;
        }
        let inv = [splat(1.0) / lx, splat(1.0) / ly, inv_z[h]];
        let mut t0 = splat(f32::NEG_INFINITY);
        let mut t1 = splat(f32::INFINITY);
        for a in 0..3 {
            let p = splat(min[a] - lo[a]) * inv[a];
            let q = splat(max[a] - lo[a]) * inv[a];
            t0 = t0.fast_max(p.fast_min(q));
            t1 = t1.fast_min(p.fast_max(q));
        }
        keep_nearest(t0, t1, t_min, usable, h, rays, prim);
    }
    left
}

/// A ray direction component made nonzero: a zero one would give 0 · ∞ = NaN in the slab
/// test; a tiny one gives the same boxes without it.
#[inline(always)]
fn nonzero(c: f32) -> f32 {
    if c.abs() < 1e-20 {
        1e-20f32.copysign(c)
    } else {
        c
    }
}

#[inline(always)]
fn fmin(a: f32, b: f32) -> f32 {
    if a < b { a } else { b }
}

#[inline(always)]
fn fmax(a: f32, b: f32) -> f32 {
    if a > b { a } else { b }
}

/// The entry distance of a ray into a node's box within `[t_min, t_max]`, if it meets it.
/// `inv` is the reciprocal direction (finite) and `oi` the origin times it.
#[inline(always)]
fn slab(oi: &[f32; 3], inv: &[f32; 3], node: &Node, t_min: f32, t_max: f32) -> Option<f32> {
    let (min, max) = (&node.min, &node.max);
    let x0 = min[0] * inv[0] - oi[0];
    let x1 = max[0] * inv[0] - oi[0];
    let y0 = min[1] * inv[1] - oi[1];
    let y1 = max[1] * inv[1] - oi[1];
    let z0 = min[2] * inv[2] - oi[2];
    let z1 = max[2] * inv[2] - oi[2];
    let t0 = fmax(fmax(fmin(x0, x1), fmin(y0, y1)), fmax(fmin(z0, z1), t_min));
    let t1 = fmin(fmin(fmax(x0, x1), fmax(y0, y1)), fmin(fmax(z0, z1), t_max));
    (t0 <= t1).then_some(t0)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use proptest::prelude::*;

    pub(crate) fn v(a: [f32; 3]) -> V3 {
        V3::new(a[0], a[1], a[2])
    }

    /// A random primitive inside the box [-5, 5]^3.
    pub(crate) fn arb_prim() -> impl Strategy<Value = PrimShape> {
        let p = prop::array::uniform3(-5.0f32..5.0);
        let e = prop::array::uniform3(0.05f32..1.5);
        prop_oneof![
            (p.clone(), e.clone()).prop_map(|(c, e)| PrimShape::Box {
                min: v(c),
                max: v(c) + v(e)
            }),
            (p.clone(), 0.05f32..1.0, 0.1f32..3.0, prop::bool::ANY).prop_map(|(c, r, l, y)| {
                if y {
                    PrimShape::Cylinder {
                        axis: 1,
                        c0: c[0],
                        c1: c[2],
                        r,
                        lo: c[1],
                        hi: c[1] + l,
                    }
                } else {
                    PrimShape::Cylinder {
                        axis: 2,
                        c0: c[0],
                        c1: c[1],
                        r,
                        lo: c[2],
                        hi: c[2] + l,
                    }
                }
            }),
            (p.clone(), e.clone(), -3.2f32..3.2).prop_map(|(c, e, a)| PrimShape::Slab {
                center: v(c),
                cos: a.cos(),
                sin: a.sin(),
                half: v(e) * 0.5,
            }),
            (
                p,
                e,
                -3.2f32..3.2,
                prop::sample::select(vec![-1.0f32, 0.0, 1.0])
            )
                .prop_map(|(c, e, a, clip)| {
                    PrimShape::Ellipsoid {
                        center: v(c),
                        cos: a.cos(),
                        sin: a.sin(),
                        inv_semi: V3::new(1.0 / e[0], 1.0 / e[1], 1.0 / e[2]),
                        clip,
                    }
                }),
        ]
    }

    /// Whether a point lies inside a primitive's solid (with a tolerance band).
    fn inside(s: &PrimShape, p: V3, tol: f32) -> bool {
        match *s {
            PrimShape::Box { min, max } => {
                (0..3).all(|i| p[i] >= min[i] - tol && p[i] <= max[i] + tol)
            }
            PrimShape::Cylinder {
                axis,
                c0,
                c1,
                r,
                lo,
                hi,
            } => {
                let (a, q0, q1) = if axis == 1 {
                    (p.y, p.x, p.z)
                } else {
                    (p.z, p.x, p.y)
                };
                (q0 - c0).hypot(q1 - c1) <= r + tol && a >= lo - tol && a <= hi + tol
            }
            PrimShape::Slab {
                center,
                cos,
                sin,
                half,
            } => {
                let l = to_local(p, center, cos, sin);
                (0..3).all(|i| l[i].abs() <= half[i] + tol)
            }
            PrimShape::Ellipsoid {
                center,
                cos,
                sin,
                inv_semi,
                clip,
            } => {
                let l = to_local(p, center, cos, sin);
                let q = l.component_mul(&inv_semi);
                let tol_n = tol * inv_semi.max();
                q.norm() <= 1.0 + tol_n && clip * l.y >= -tol
            }
        }
    }

    /// A packet from `o` with lane `i` along `dir(i)` and its best hit so far `best[i]`.
    fn packet(o: V3, dir: impl Fn(usize) -> V3, best: &[f32]) -> Packet {
        Packet {
            origin: o,
            dir: std::array::from_fn(dir),
            t_best: std::array::from_fn(|i| best[i]),
            prim: [u32::MAX; PACKET],
        }
    }

    /// Every lane of `rays` holds `want(i)` as its hit on primitive `prim`, where that is a
    /// hit, or else what it held `before`, bit for bit.
    fn lanes_hold(
        rays: &Packet,
        before: &Packet,
        prim: u32,
        want: impl Fn(usize) -> Option<f32>,
    ) -> Result<(), TestCaseError> {
        for i in 0..PACKET {
            match want(i) {
                Some(t) => {
                    prop_assert_eq!(rays.t_best[i].to_bits(), t.to_bits(), "lane {}", i);
                    prop_assert_eq!(rays.prim[i], prim);
                }
                None => {
                    prop_assert_eq!(
                        rays.t_best[i].to_bits(),
                        before.t_best[i].to_bits(),
                        "lane {}",
                        i
                    );
                    prop_assert_eq!(rays.prim[i], u32::MAX);
                }
            }
        }
        Ok(())
    }

    proptest! {
        /// The BVH's closest hit is the brute-force closest hit over all primitives.
        #[test]
        fn bvh_closest_equals_brute_force(
            shapes in prop::collection::vec(arb_prim(), 1..60),
            rays in prop::collection::vec((prop::array::uniform3(-8.0f32..8.0), prop::array::uniform3(-1.0f32..1.0)), 50),
        ) {
            let prims: Vec<Prim> = shapes
                .iter()
                .enumerate()
                .map(|(i, s)| Prim { shape: *s, material: 0, id: i as u32, texture: 0 })
                .collect();
            let bvh = Bvh::build(prims.clone());
            for (o, d) in rays {
                let (o, d) = (v(o), v(d));
                if d.norm() < 1e-3 {
                    continue;
                }
                let brute = prims
                    .iter()
                    .filter_map(|p| p.shape.hit_t(o, d, 1e-4, f32::INFINITY).map(|t| (t, p.id)))
                    .min_by(|a, b| a.0.total_cmp(&b.0));
                let got = bvh.closest(o, d, 1e-4, f32::INFINITY).map(|(t, i)| (t, bvh.prims[i as usize].id));
                match (brute, got) {
                    (None, None) => {}
                    (Some((tb, _)), Some((tg, _))) => prop_assert!((tb - tg).abs() <= 1e-5 * tb.max(1.0), "{tb} vs {tg}"),
                    other => prop_assert!(false, "{other:?}"),
                }
            }
        }

        /// A reported hit lies on the primitive's surface: inside the solid, and just before
        /// it the ray is outside (for rays that start outside); the normal points outwards.
        #[test]
        fn hits_lie_on_the_surface(
            shape in arb_prim(),
            o in prop::array::uniform3(-8.0f32..8.0),
            target in prop::array::uniform3(-5.0f32..5.0),
        ) {
            let o = v(o);
            prop_assume!(!inside(&shape, o, 1e-3));
            let d = v(target) - o;
            prop_assume!(d.norm() > 1e-2);
            if let Some(t) = shape.hit_t(o, d, 1e-4, f32::INFINITY) {
                let p = o + d * t;
                prop_assert!(inside(&shape, p, 2e-3), "hit {p:?} off the solid");
                let before = o + d * (t - 2e-3 / d.norm());
                prop_assert!(!inside(&shape, before, -1e-3) , "the ray was inside before its hit");
                let n = shape.surface(p).normal;
                prop_assert!((n.norm() - 1.0).abs() < 1e-3);
                prop_assert!(!inside(&shape, p + n * 5e-3, 0.0) || inside(&shape, p - n * 5e-3, 0.0));
            } else {
                // A miss: the segment towards the target never enters the solid.
                for k in 0..=200 {
                    let p = o + d * (k as f32 / 200.0);
                    prop_assert!(!inside(&shape, p, -2e-3), "missed a point inside at {p:?}");
                }
            }
        }

        /// The eight-lane slab test gives every lane it keeps `hit_t`'s answer, bit for bit, and
        /// leaves the rest untouched and returned: slabs turned by any angle (exactly 0, ±π/2
        /// and π among them), the origin inside some, directions with tiny components before
        /// and after the turn, lanes whose best hit is already nearer, lanes left out.
        #[test]
        #[allow(clippy::approx_constant)] // 1.5707 is the organisers' yaw of a turned plant, not π/2
        fn turned_box_packet_is_hit_t_lane_by_lane(
            c in prop::array::uniform3(-6.0f32..6.0),
            ext in prop::array::uniform3(prop_oneof![0.0f32..4.0, Just(0.0)]),
            angle in prop_oneof![-3.2f32..3.2, prop::sample::select(vec![0.0f32, 1.5707, -1.5707, std::f32::consts::FRAC_PI_2, std::f32::consts::PI])],
            diagonal in any::<bool>(),
            o in prop::array::uniform3(-6.0f32..6.0),
            aims in prop::collection::vec((prop::array::uniform3(-0.2f32..1.2), 0u8..12), PACKET),
            best in prop::collection::vec(prop_oneof![3 => Just(f32::INFINITY), 1 => 0.0f32..20.0], PACKET),
            lanes in any::<u16>(),
        ) {
            let (center, half, o) = (v(c), v(ext) * 0.5, v(o));
            // A diagonal turn with cos = sin exactly, where a direction with dy = ∓dx has a turned
            // x or y of exactly 0: a lane the eight-lane test leaves.
            let (cos, sin) = if diagonal {
                (std::f32::consts::FRAC_1_SQRT_2, std::f32::consts::FRAC_1_SQRT_2)
            } else {
                (angle.cos(), angle.sin())
            };
            let shape = PrimShape::Slab { center, cos, sin, half };
            // Rays aimed at, and just past, the slab; some with a tiny or zero component, before
            // or after the turn.
            let dir = |(f, tiny): &([f32; 3], u8)| {
                let local = -half + (half * 2.0).component_mul(&v(*f));
                let mut d = center + dir_to_world(local, cos, sin) - o;
                match *tiny {
                    k @ 0..=2 => d[k as usize] = 1e-7 * d[k as usize].signum(),
                    k @ 3..=4 => d[k as usize - 3] = 1e-31,
                    5 => d[0] = 0.0,
                    6 => d[1] = -d[0],
                    7 => d[1] = d[0],
                    _ => {}
                }
                d
            };
            let mut rays = packet(o, |i| dir(&aims[i]), &best);
            let (inv, wide) = box_reciprocals(&rays);
            let lanes = u32::from(lanes) & wide;
            let t_min = 1e-4;
            let before = rays.clone();
            let left = turned_box_packet((center, cos, sin, half), &[inv[2][0], inv[2][1]], t_min, lanes, &mut rays, 7);
            prop_assert_eq!(left & !lanes, 0);
            lanes_hold(&rays, &before, 7, |i| {
                ((lanes & !left) & (1 << i) != 0)
                    .then(|| shape.hit_t(o, before.dir[i], t_min, before.t_best[i]))
                    .flatten()
            })?;
        }

        /// The eight-lane box test gives every lane `box_t`'s answer, bit for bit: boxes near
        /// and around the origin (the origin inside some), directions with tiny components,
        /// lanes whose best hit is already nearer, lanes left out.
        #[test]
        fn box_packet_is_box_t_lane_by_lane(
            lo in prop::array::uniform3(-6.0f32..6.0),
            ext in prop::array::uniform3(prop_oneof![0.0f32..4.0, Just(0.0)]),
            o in prop::array::uniform3(-6.0f32..6.0),
            at_entry in any::<bool>(),
            aims in prop::collection::vec((prop::array::uniform3(-0.2f32..1.2), 0u8..8), PACKET),
            best in prop::collection::vec(prop_oneof![3 => Just(f32::INFINITY), 1 => 0.0f32..20.0], PACKET),
            lanes in any::<u16>(),
        ) {
            let (min, o) = (v(lo), v(o));
            let max = min + v(ext);
            // Rays aimed at, and just past, the box; some with a tiny component.
            let dir = |(f, tiny): &([f32; 3], u8)| {
                let mut d = min + v(ext).component_mul(&v(*f)) - o;
                if *tiny < 3 {
                    d[*tiny as usize] = 1e-7 * d[*tiny as usize].signum();
                }
                d
            };
            let mut rays = packet(o, |i| dir(&aims[i]), &best);
            let (inv, wide) = box_reciprocals(&rays);
            let lanes = u32::from(lanes) & wide;
            // Flat boxes give t0 == t1; a t_min at a lane's entry plane gives t0 == t_min.
            let t_min = if at_entry { (min[0] - o[0]) * (1.0 / rays.dir[0][0]) } else { 1e-4 };
            let before = rays.clone();
            box_packet(o, &inv, min, max, t_min, lanes, &mut rays, 7);
            lanes_hold(&rays, &before, 7, |i| {
                (lanes & (1 << i) != 0)
                    .then(|| box_t(o, before.dir[i], min, max, t_min, before.t_best[i]))
                    .flatten()
            })?;
        }
    }
}
