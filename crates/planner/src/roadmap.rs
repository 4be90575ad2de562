//! Collision-free paths between any two points of the free space, as a visibility graph in the
//! horizontal plane.
//!
//! Every obstacle is taken as a full-height column over its footprint (its box's x–y extent),
//! grown by the clearance; overlapping footprints are merged into their bounding rectangle
//! until none overlap. Flying over or under an obstacle is thus never planned, which also keeps
//! the UAV off the space above the shelf units. The arena is shrunk by the clearance. The
//! shortest path between two points avoiding axis-aligned rectangles is a polyline through
//! rectangle corners (the visibility graph, Lozano-Pérez & Wesley 1979); corners are pushed out
//! by a small margin so that paths do not graze the grown boundary. Heights are interpolated
//! along the horizontal path between the two ends' heights, inside the arena's shrunk z range.
//!
//! Cost: building the graph is O(c²·r) for c corners and r rectangles; each query adds its two
//! points and runs Dijkstra, O(c² + c·r).

use crate::error::{PlannerError, Result};

/// An axis-aligned box, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Box3 {
    /// Low corner.
    pub min: [f64; 3],
    /// High corner.
    pub max: [f64; 3],
}

/// An axis-aligned rectangle in the horizontal plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect2 {
    /// Low corner (x, y).
    pub min: [f64; 2],
    /// High corner (x, y).
    pub max: [f64; 2],
}

impl Rect2 {
    fn overlaps(&self, o: &Rect2) -> bool {
        self.min[0] < o.max[0]
            && o.min[0] < self.max[0]
            && self.min[1] < o.max[1]
            && o.min[1] < self.max[1]
    }

    fn union(&self, o: &Rect2) -> Rect2 {
        Rect2 {
            min: [self.min[0].min(o.min[0]), self.min[1].min(o.min[1])],
            max: [self.max[0].max(o.max[0]), self.max[1].max(o.max[1])],
        }
    }

    /// Whether the point is strictly inside.
    pub fn contains(&self, p: [f64; 2]) -> bool {
        p[0] > self.min[0] && p[0] < self.max[0] && p[1] > self.min[1] && p[1] < self.max[1]
    }

    /// Whether the open segment a–b passes through the rectangle's interior (Liang–Barsky
    /// clipping against the open rectangle).
    pub fn cut_by(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        let d = [b[0] - a[0], b[1] - a[1]];
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for k in 0..2 {
            if d[k].abs() < 1e-15 {
                if a[k] <= self.min[k] || a[k] >= self.max[k] {
                    return false;
                }
            } else {
                let (mut lo, mut hi) = ((self.min[k] - a[k]) / d[k], (self.max[k] - a[k]) / d[k]);
                if lo > hi {
                    std::mem::swap(&mut lo, &mut hi);
                }
                t0 = t0.max(lo);
                t1 = t1.min(hi);
            }
        }
        // A proper overlap of positive length inside the open rectangle.
        t1 - t0 > 1e-9
    }
}

/// The free space of a mission: the arena, the obstacles and the clearance to keep.
#[derive(Debug, Clone)]
pub struct Roadmap {
    arena: Box3,
    clearance: f64,
    wall_clearance: f64,
    rects: Vec<Rect2>,
    corners: Vec<[f64; 2]>,
    /// Visibility between corners, row-major.
    visible: Vec<bool>,
}

/// Margin by which corners are pushed outward, metres.
const CORNER_MARGIN: f64 = 0.05;

impl Roadmap {
    /// The roadmap of `obstacles` inside `arena`, keeping `clearance` from every obstacle and
    /// `wall_clearance` from the arena's walls, floor and ceiling.
    ///
    /// # Errors
    /// [`PlannerError::BadScene`] for a non-positive clearance or an arena too small for it.
    pub fn new(
        arena: Box3,
        obstacles: &[Box3],
        clearance: f64,
        wall_clearance: f64,
    ) -> Result<Self> {
        for (name, c) in [("clearance", clearance), ("wall clearance", wall_clearance)] {
            if !(c.is_finite() && c > 0.0) {
                return Err(PlannerError::BadScene(format!(
                    "{name} {c} must be positive"
                )));
            }
        }
        if (0..3).any(|k| arena.max[k] - arena.min[k] <= 2.0 * wall_clearance) {
            return Err(PlannerError::BadScene(
                "the arena is smaller than twice the clearance".into(),
            ));
        }
        let mut rects: Vec<Rect2> = obstacles
            .iter()
            .map(|b| Rect2 {
                min: [b.min[0] - clearance, b.min[1] - clearance],
                max: [b.max[0] + clearance, b.max[1] + clearance],
            })
            .collect();
        // Merge overlapping footprints into their bounding rectangles until none overlap.
        loop {
            let mut merged = false;
            'scan: for i in 0..rects.len() {
                for j in i + 1..rects.len() {
                    if rects[i].overlaps(&rects[j]) {
                        rects[i] = rects[i].union(&rects[j]);
                        rects.swap_remove(j);
                        merged = true;
                        break 'scan;
                    }
                }
            }
            if !merged {
                break;
            }
        }
        let mut me = Self {
            arena,
            clearance,
            wall_clearance,
            rects,
            corners: Vec::new(),
            visible: Vec::new(),
        };
        let m = CORNER_MARGIN;
        let corners: Vec<[f64; 2]> = me
            .rects
            .iter()
            .flat_map(|r| {
                [
                    [r.min[0] - m, r.min[1] - m],
                    [r.max[0] + m, r.min[1] - m],
                    [r.min[0] - m, r.max[1] + m],
                    [r.max[0] + m, r.max[1] + m],
                ]
            })
            .filter(|&c| me.free_xy(c))
            .collect();
        let n = corners.len();
        let mut visible = vec![false; n * n];
        for i in 0..n {
            for j in i + 1..n {
                let v = me.segment_free_xy(corners[i], corners[j]);
                visible[i * n + j] = v;
                visible[j * n + i] = v;
            }
        }
        me.corners = corners;
        me.visible = visible;
        Ok(me)
    }

    /// The merged, grown footprints (for drawing).
    pub fn footprints(&self) -> &[Rect2] {
        &self.rects
    }

    /// The clearance kept.
    pub fn clearance(&self) -> f64 {
        self.clearance
    }

    /// The arena.
    pub fn arena(&self) -> Box3 {
        self.arena
    }

    fn free_xy(&self, p: [f64; 2]) -> bool {
        let c = self.wall_clearance;
        p[0] >= self.arena.min[0] + c
            && p[0] <= self.arena.max[0] - c
            && p[1] >= self.arena.min[1] + c
            && p[1] <= self.arena.max[1] - c
            && !self.rects.iter().any(|r| r.contains(p))
    }

    /// Whether a point keeps the clearance from every obstacle and the arena's walls, floor and
    /// ceiling.
    pub fn is_free(&self, p: [f64; 3]) -> bool {
        let c = self.wall_clearance;
        self.free_xy([p[0], p[1]]) && p[2] >= self.arena.min[2] + c && p[2] <= self.arena.max[2] - c
    }

    fn segment_free_xy(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        // The free part of the arena is convex, so only the rectangles can cut a segment
        // between two free points.
        !self.rects.iter().any(|r| r.cut_by(a, b))
    }

    /// The shortest collision-free polyline from `a` to `b` (both included), heights
    /// interpolated along the horizontal length.
    ///
    /// # Errors
    /// [`PlannerError::Unreachable`] when an end is not free or no path joins them.
    pub fn path(&self, a: [f64; 3], b: [f64; 3]) -> Result<Vec<[f64; 3]>> {
        for (name, p) in [("start", a), ("end", b)] {
            if !self.is_free(p) {
                return Err(PlannerError::Unreachable(format!(
                    "the {name} ({:.2}, {:.2}, {:.2}) is inside an obstacle's clearance or outside the arena",
                    p[0], p[1], p[2]
                )));
            }
        }
        let xy = self.path_xy([a[0], a[1]], [b[0], b[1]])?;
        Ok(lift(&xy, a, b))
    }

    /// The horizontal part of [`Roadmap::path`] between two free points: the straight segment
    /// when it is free, else the shortest way round over the corners. A path's horizontal
    /// course depends on its ends' x and y alone.
    pub(crate) fn path_xy(&self, a2: [f64; 2], b2: [f64; 2]) -> Result<Vec<[f64; 2]>> {
        if self.segment_free_xy(a2, b2) {
            Ok(vec![a2, b2])
        } else {
            self.dijkstra(a2, b2)
        }
    }

    fn dijkstra(&self, a: [f64; 2], b: [f64; 2]) -> Result<Vec<[f64; 2]>> {
        let n = self.corners.len();
        // Nodes: corners 0..n, a = n, b = n + 1.
        let node = |i: usize| {
            if i < n {
                self.corners[i]
            } else if i == n {
                a
            } else {
                b
            }
        };
        let see = |i: usize, j: usize| -> bool {
            if i < n && j < n {
                self.visible[i * n + j]
            } else {
                self.segment_free_xy(node(i), node(j))
            }
        };
        let total = n + 2;
        let mut dist = vec![f64::INFINITY; total];
        let mut prev = vec![usize::MAX; total];
        let mut done = vec![false; total];
        dist[n] = 0.0;
        for _ in 0..total {
            let Some(u) = (0..total)
                .filter(|&i| !done[i] && dist[i].is_finite())
                .min_by(|&i, &j| dist[i].total_cmp(&dist[j]))
            else {
                break;
            };
            done[u] = true;
            if u == n + 1 {
                break;
            }
            for v in 0..total {
                if done[v] || v == u || !see(u, v) {
                    continue;
                }
                let d = dist[u] + dist2(node(u), node(v));
                if d < dist[v] {
                    dist[v] = d;
                    prev[v] = u;
                }
            }
        }
        if !dist[n + 1].is_finite() {
            return Err(PlannerError::Unreachable(format!(
                "no collision-free path from ({:.2}, {:.2}) to ({:.2}, {:.2})",
                a[0], a[1], b[0], b[1]
            )));
        }
        let mut path = vec![b];
        let mut v = n + 1;
        while prev[v] != usize::MAX {
            v = prev[v];
            path.push(node(v));
        }
        path.reverse();
        Ok(path)
    }
}

/// A horizontal path from `a` to `b` with heights interpolated along its length (the ends
/// exactly as given).
pub(crate) fn lift(xy: &[[f64; 2]], a: [f64; 3], b: [f64; 3]) -> Vec<[f64; 3]> {
    let total: f64 = xy.windows(2).map(|w| dist2(w[0], w[1])).sum();
    let mut out = Vec::with_capacity(xy.len());
    let mut run = 0.0;
    for (i, p) in xy.iter().enumerate() {
        if i > 0 {
            run += dist2(xy[i - 1], *p);
        }
        // A purely vertical move has no horizontal length: its last point is the end.
        let f = if total > 1e-12 {
            run / total
        } else if i + 1 == xy.len() {
            1.0
        } else {
            0.0
        };
        out.push([p[0], p[1], a[2] + (b[2] - a[2]) * f]);
    }
    // The ends exactly as given.
    if let Some(last) = out.last_mut() {
        *last = b;
    }
    out[0] = a;
    out
}

/// A horizontal course with the fraction of its length at each point, as [`lift`] computes
/// them: the course lifts between any two heights without recomputing its lengths.
#[derive(Debug, Clone)]
pub(crate) struct Course {
    xy: Vec<[f64; 2]>,
    fraction: Vec<f64>,
}

impl Course {
    pub(crate) fn new(xy: Vec<[f64; 2]>) -> Self {
        let total: f64 = xy.windows(2).map(|w| dist2(w[0], w[1])).sum();
        let mut run = 0.0;
        let fraction = (0..xy.len())
            .map(|i| {
                if i > 0 {
                    run += dist2(xy[i - 1], xy[i]);
                }
                if total > 1e-12 {
                    run / total
                } else if i + 1 == xy.len() {
                    1.0
                } else {
                    0.0
                }
            })
            .collect();
        Course { xy, fraction }
    }

    /// Point `i` of [`lift`]`(xy, a, b)`, bit for bit, without building the path.
    pub(crate) fn lifted(&self, i: usize, a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
        if i == 0 {
            a
        } else if i + 1 == self.xy.len() {
            b
        } else {
            let p = self.xy[i];
            [p[0], p[1], a[2] + (b[2] - a[2]) * self.fraction[i]]
        }
    }

    /// How many points the lifted path has.
    pub(crate) fn len(&self) -> usize {
        self.xy.len()
    }
}

fn dist2(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}
