//! Time-optimal path parametrisation by reachability analysis (TOPP-RA; Pham & Pham, "A New
//! Approach to Time-Optimal Path Parameterization Based on Reachability Analysis", IEEE T-RO
//! 2018), under per-coordinate velocity and acceleration limits.
//!
//! With `x = ṡ²` and `u = s̈`, coordinate j moves at `p′ⱼ ṡ` and accelerates at
//! `p′ⱼ u + p″ⱼ x`; the limits `|p′ⱼ| √x ≤ vⱼ` and `|p′ⱼ u + p″ⱼ x| ≤ aⱼ` are linear in (u, x).
//! On a grid `s₀ < … < s_N` with `x_{i+1} = x_i + 2 Δᵢ uᵢ`:
//! 1. backward pass: the controllable sets `K_N = {0}` and `Kᵢ` = the x from which some
//!    admissible u reaches `K_{i+1}`, each the min and max of x over a two-variable linear
//!    programme, solved exactly by Newton steps on its concave feasibility function (a few
//!    O(m) steps; see `x_range`) and checked in the tests against enumerating every vertex of
//!    its polygon;
//! 2. forward pass: from `x₀ = 0`, the greedy largest admissible `uᵢ` that keeps `x_{i+1}` in
//!    `K_{i+1}`.
//!
//! The result is time-optimal for the grid (Pham & Pham, Theorem 2), starts and ends at rest,
//! and costs O(N) small LPs. Between grid points `s̈` is constant. The discretisation is the
//! paper's "interpolation" scheme: each interval's (uᵢ, xᵢ) must satisfy the constraints at both
//! of its ends (at `s_{i+1}` with `x_{i+1} = xᵢ + 2Δᵢuᵢ`), the grid holds the path's
//! breakpoints (where a spline's |p″| peaks), and the limits are scaled by `safety`; together
//! they keep the motion within the limits in between too (the tests sample at 1 kHz).

use crate::error::{PlannerError, Result};
use crate::path::{GeometricPath, interval_from, interval_of};

/// Per-coordinate limits (the same order as the path's coordinates).
#[derive(Debug, Clone, PartialEq)]
pub struct Limits {
    /// Largest |velocity| per coordinate.
    pub velocity: Vec<f64>,
    /// Largest |acceleration| per coordinate.
    pub acceleration: Vec<f64>,
}

impl Limits {
    /// The ICUAS 2024 tracker's limits for (x, y, z, yaw): 5 m/s on each axis, 1.5 m/s² (x, y)
    /// and 1.0 m/s² (z), 2.5 rad/s and 1.5 rad/s² in yaw.
    pub fn icuas24() -> Self {
        Self {
            velocity: vec![5.0, 5.0, 5.0, 2.5],
            acceleration: vec![1.5, 1.5, 1.0, 1.5],
        }
    }

    fn check(&self, dim: usize) -> Result<()> {
        if self.velocity.len() != dim || self.acceleration.len() != dim {
            return Err(PlannerError::BadLimits(format!(
                "{} velocity and {} acceleration limits for a {dim}-coordinate path",
                self.velocity.len(),
                self.acceleration.len()
            )));
        }
        for (name, v) in self
            .velocity
            .iter()
            .map(|v| ("velocity", v))
            .chain(self.acceleration.iter().map(|a| ("acceleration", a)))
        {
            if !(v.is_finite() && *v > 0.0) {
                return Err(PlannerError::BadLimits(format!(
                    "a {name} limit of {v}: limits must be positive and finite"
                )));
            }
        }
        Ok(())
    }
}

/// Grid and margin of [`parametrize`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToppraParams {
    /// Largest grid step along the path parameter.
    pub max_step: f64,
    /// Fewest grid intervals.
    pub min_intervals: usize,
    /// The limits are applied scaled by this (< 1 leaves room for the variation between grid
    /// points).
    pub safety: f64,
}

impl Default for ToppraParams {
    fn default() -> Self {
        Self {
            max_step: 0.02,
            min_intervals: 100,
            safety: 0.995,
        }
    }
}

/// The time-optimal profile on the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    /// Grid of the path parameter.
    pub s: Vec<f64>,
    /// ṡ at each grid point.
    pub sd: Vec<f64>,
    /// s̈ on each interval (constant there).
    pub sdd: Vec<f64>,
    /// Time at each grid point.
    pub t: Vec<f64>,
}

impl Profile {
    /// Total time.
    pub fn duration(&self) -> f64 {
        self.t.last().copied().unwrap_or(0.0)
    }

    /// (s, ṡ, s̈) at time `t` (clamped to the profile).
    pub fn at(&self, t: f64) -> (f64, f64, f64) {
        let n = self.s.len();
        if n == 0 {
            return (0.0, 0.0, 0.0);
        }
        let t = t.clamp(0.0, self.duration());
        self.at_interval(interval_of(&self.t, t), t)
    }

    /// [`at`](Self::at) for times met mostly in increasing order (sampling the profile):
    /// `cursor` notes the interval of the last call (start it at 0), so the next is found in
    /// O(1) instead of searching. The values are exactly `at`'s.
    pub fn at_sweep(&self, cursor: &mut usize, t: f64) -> (f64, f64, f64) {
        let n = self.s.len();
        if n == 0 {
            return (0.0, 0.0, 0.0);
        }
        let t = t.clamp(0.0, self.duration());
        self.at_interval(interval_from(&self.t, cursor, t), t)
    }

    fn at_interval(&self, i: usize, t: f64) -> (f64, f64, f64) {
        if self.s.len() < 2 {
            return (self.s[0], 0.0, 0.0);
        }
        let tau = t - self.t[i];
        let u = self.sdd[i];
        let s = (self.s[i] + self.sd[i] * tau + 0.5 * u * tau * tau).min(self.s[i + 1]);
        let sd = (self.sd[i] + u * tau).max(0.0);
        (s, sd, u)
    }
}

/// One constraint `a·u + b·x ≤ c`.
#[doc(hidden)]
#[derive(Clone, Copy, Debug)]
pub struct Row {
    /// The factor of u.
    pub a: f64,
    /// The factor of x.
    pub b: f64,
    /// The bound.
    pub c: f64,
}

/// |p′·u + p″·x| ≤ `a` for one coordinate with path derivatives `dp`, `ddp`: its acceleration.
fn acceleration_rows(dp: f64, ddp: f64, a: f64, out: &mut Vec<Row>) {
    out.push(Row {
        a: dp,
        b: ddp,
        c: a,
    });
    out.push(Row {
        a: -dp,
        b: -ddp,
        c: a,
    });
}

/// The constraints at one grid point with path derivatives `dp`, `ddp`.
fn rows_at(dp: &[f64], ddp: &[f64], lim: &Limits, safety: f64, out: &mut Vec<Row>) {
    out.clear();
    for j in 0..dp.len() {
        let (v, a) = (lim.velocity[j] * safety, lim.acceleration[j] * safety);
        if dp[j].abs() > 1e-12 {
            out.push(Row {
                a: 0.0,
                b: dp[j] * dp[j],
                c: v * v,
            });
        }
        acceleration_rows(dp[j], ddp[j], a, out);
    }
    // x ≥ 0 and a cap for paths that stand still in every coordinate.
    out.push(Row {
        a: 0.0,
        b: -1.0,
        c: 0.0,
    });
    out.push(Row {
        a: 0.0,
        b: 1.0,
        c: 1e8,
    });
}

/// A set of rows with those without u folded into bounds on x, `[x_lo, x_hi]` (x ≥ 0
/// always), and those with u (at most 64) in `with_u[..m]`.
struct Folded {
    x_lo: f64,
    x_hi: f64,
    with_u: [Row; 64],
    m: usize,
}

impl Folded {
    /// None when a row without u holds for no x.
    fn of(rows: &[Row]) -> Option<Self> {
        let mut f = Self {
            x_lo: 0.0,
            x_hi: f64::INFINITY,
            with_u: [Row {
                a: 0.0,
                b: 0.0,
                c: 0.0,
            }; 64],
            m: 0,
        };
        for r in rows {
            if r.a.abs() <= 1e-15 {
                if r.b > 1e-15 {
                    f.x_hi = f.x_hi.min(r.c / r.b);
                } else if r.b < -1e-15 {
                    f.x_lo = f.x_lo.max(r.c / r.b);
                } else if r.c < -1e-9 * (1.0 + r.c.abs()) {
                    return None;
                }
            } else if f.m < f.with_u.len() {
                f.with_u[f.m] = *r;
                f.m += 1;
            }
        }
        Some(f)
    }

    fn with_u(&self) -> &[Row] {
        &self.with_u[..self.m]
    }
}

/// Min and max of x over {(u, x): every row} (None if empty), in O(m) per step.
///
/// Rows without u bound x to `[x_lo, x_hi]`. The others bound u: from above, `U(x)` = the
/// least `(c − b·x) / a` over rows with a > 0, and from below, `L(x)` = the greatest over
/// rows with a < 0. An x is feasible when `g(x) = U(x) − L(x) ≥ 0`; U is concave and L convex,
/// so g is concave and the feasible x form an interval. Its top is found from `x_hi` down by
/// Newton steps on g: at an infeasible x, the rows active in U and L give a line that lies
/// above g everywhere, so its root lies between the top and x; step to it. g is piecewise
/// linear, so each step activates another pair of rows and a few steps (2–4 here) reach the
/// top exactly. The bottom likewise from `x_lo` up. Both are vertices of the polygon, as
/// [`x_range_by_vertices`]'s are, and both are checked against every row with its tolerance;
/// where the steps do not settle on a point that passes (an empty polygon, or round-off at a
/// degenerate vertex), the enumeration decides.
#[doc(hidden)]
pub fn x_range(rows: &[Row]) -> Option<(f64, f64)> {
    let folded = Folded::of(rows)?;
    let (x_lo, x_hi, with_u) = (folded.x_lo, folded.x_hi, folded.with_u());
    let x_lo_tol = x_lo - 1e-9 * (1.0 + x_lo.abs());
    let x_hi_tol = x_hi + 1e-9 * (1.0 + x_hi.abs());
    let ordered = x_lo_tol <= x_hi_tol;
    if !ordered {
        return None;
    }
    if !x_hi.is_finite() {
        return x_range_by_vertices(rows);
    }
    // g at x, and the slope of the line of its active rows.
    let g = |x: f64| {
        let (mut up, mut up_slope) = (f64::INFINITY, 0.0);
        let (mut down, mut down_slope) = (f64::NEG_INFINITY, 0.0);
        for r in with_u {
            let bound = (r.c - r.b * x) / r.a;
            if r.a > 0.0 {
                if bound < up {
                    (up, up_slope) = (bound, -r.b / r.a);
                }
            } else if bound > down {
                (down, down_slope) = (bound, -r.b / r.a);
            }
        }
        (up - down, up_slope - down_slope)
    };
    // Whether some u meets every row at x within the enumeration's tolerance (1e-9 relative).
    let feasible = |x: f64| {
        let (mut up, mut down) = (f64::INFINITY, f64::NEG_INFINITY);
        for r in with_u {
            let bound = (r.c + 1e-9 * (1.0 + r.c.abs()) - r.b * x) / r.a;
            if r.a > 0.0 {
                up = up.min(bound);
            } else {
                down = down.max(bound);
            }
        }
        down <= up
    };
    // Newton steps from `start` towards `dir` (−1 down from the top, +1 up from the bottom);
    // None when they do not settle on a point (then the enumeration decides).
    let search = |start: f64, dir: f64, stop: f64| -> Option<f64> {
        let mut x = start;
        for _ in 0..64 {
            let (gx, slope) = g(x);
            if gx >= 0.0 {
                return Some(x);
            }
            // g grows towards `dir` only on a line that slopes that way.
            let towards = slope * dir > 0.0;
            if !gx.is_finite() || !towards {
                return None;
            }
            let next = x - gx / slope;
            if (next - stop) * dir > 0.0 || !next.is_finite() {
                return None;
            }
            // A step that does not move is round-off at the vertex.
            if next == x {
                return Some(x);
            }
            x = next;
        }
        None
    };
    let (Some(hi), Some(lo)) = (search(x_hi, -1.0, x_lo_tol), search(x_lo, 1.0, x_hi_tol)) else {
        return x_range_by_vertices(rows);
    };
    if !(feasible(hi) && feasible(lo)) {
        return x_range_by_vertices(rows);
    }
    (lo <= hi).then_some((lo.max(0.0), hi.max(0.0)))
}

/// Min and max of x over {(u, x): every row} (None if empty), by vertex enumeration: the
/// reference that [`x_range`] is tested against (O(m³) for m rows).
#[doc(hidden)]
pub fn x_range_by_vertices(rows: &[Row]) -> Option<(f64, f64)> {
    // Rows without u only bound x: fold them into [x_lo, x_hi] first, so that the vertex
    // enumeration runs over the rows with u alone (about 20 instead of 30: a third of the work).
    let folded = Folded::of(rows)?;
    let (x_lo, x_hi, with_u) = (folded.x_lo, folded.x_hi, folded.with_u());
    let tol = |r: &Row| 1e-9 * (1.0 + r.c.abs());
    let feasible = |u: f64, x: f64| {
        x >= x_lo - 1e-9 * (1.0 + x_lo.abs())
            && x <= x_hi + 1e-9 * (1.0 + x_hi.abs())
            && with_u.iter().all(|r| r.a * u + r.b * x <= r.c + tol(r))
    };
    // The x-bounds as lines x = x_lo and x = x_hi.
    let mut lines: Vec<Row> = with_u.to_vec();
    lines.push(Row {
        a: 0.0,
        b: -1.0,
        c: -x_lo,
    });
    if x_hi.is_finite() {
        lines.push(Row {
            a: 0.0,
            b: 1.0,
            c: x_hi,
        });
    }
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for i in 0..lines.len() {
        for j in i + 1..lines.len() {
            let (p, q) = (lines[i], lines[j]);
            let det = p.a * q.b - p.b * q.a;
            if det.abs() < 1e-14 {
                continue;
            }
            let u = (p.c * q.b - p.b * q.c) / det;
            let x = (p.a * q.c - p.c * q.a) / det;
            if feasible(u, x) {
                lo = lo.min(x);
                hi = hi.max(x);
            }
        }
    }
    (lo <= hi).then_some((lo.max(0.0), hi.max(0.0)))
}

/// The largest u with every row at x. When round-off leaves the rows barely contradictory
/// (x sits on the boundary of its controllable set), the u that violates them least.
fn max_u(rows: &[Row], x: f64) -> Option<f64> {
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for r in rows {
        let rhs = r.c - r.b * x;
        let tol = 1e-7 * (1.0 + r.c.abs() + (r.b * x).abs());
        if r.a > 1e-15 {
            hi = hi.min(rhs / r.a);
        } else if r.a < -1e-15 {
            lo = lo.max(rhs / r.a);
        } else if rhs < -tol {
            return None;
        }
    }
    if lo <= hi {
        return Some(hi);
    }
    let gap = lo - hi;
    (gap <= 1e-6 * (1.0 + lo.abs().max(hi.abs()))).then_some(0.5 * (lo + hi))
}

/// The rows of interval `i` in (u, xᵢ): those at sᵢ, those at s_{i+1} with x = xᵢ + 2Δu, and
/// the next controllable set `[lo, hi]`.
fn interval_rows<'r>(
    s: &[f64],
    grid_rows: &impl Fn(usize) -> &'r [Row],
    i: usize,
    lo: f64,
    hi: f64,
    out: &mut Vec<Row>,
) {
    let delta = s[i + 1] - s[i];
    out.clear();
    out.extend_from_slice(grid_rows(i));
    out.extend(grid_rows(i + 1).iter().map(|r| Row {
        a: r.a + 2.0 * delta * r.b,
        b: r.b,
        c: r.c,
    }));
    out.push(Row {
        a: 2.0 * delta,
        b: 1.0,
        c: hi,
    });
    out.push(Row {
        a: -2.0 * delta,
        b: -1.0,
        c: -lo,
    });
}

/// Steps of the backward pass run to guess the set at the split, from the local bounds of the
/// grid point this far on.
const WARM_UP: usize = 400;

/// Grid points from [`split_point`] to either end, at least: below this a half is not worth
/// a thread.
const MIN_HALF: usize = 256;

/// Where the backward pass may be split: the grid point of the capped window's middle (a
/// viewpoint) nearest the grid's middle, at least [`MIN_HALF`] points from either end.
fn split_point(s: &[f64], windows: &[Window], tol: f64) -> Option<usize> {
    let n = s.len().checked_sub(1)?;
    let mid = s[n / 2];
    let centre = windows
        .iter()
        .filter(|w| w.max_sd > 0.0)
        .map(|w| 0.5 * (w.from + w.to))
        .min_by(|a, b| (a - mid).abs().total_cmp(&(b - mid).abs()))?;
    let j = s.partition_point(|&v| v < centre - tol);
    (MIN_HALF..=n.saturating_sub(MIN_HALF))
        .contains(&j)
        .then_some(j)
}

/// The controllable sets K₀..Kₙ (Kₙ = {0}): Kᵢ is the x range from which interval i reaches
/// Kᵢ₊₁. Each set needs the one after it, so the pass is sequential; `split` = j runs it in
/// two halves at once: Kₙ..Kⱼ from the end, and Kⱼ₋₁..K₀ from a guess of Kⱼ.
/// The guess is the pass itself run back to j from the local bounds of the grid point
/// [`WARM_UP`] points on: the sets forget what lies beyond the constraint that binds them (the
/// view's capped speed, a curve), so it is mostly Kⱼ to the bit, and then the second half is
/// exact; else it is computed again from the true Kⱼ. Either way the sets and the first error
/// are the sequential pass's. On one thread (an evaluation's missions in parallel) the two
/// halves run one after the other: the guess's few hundred steps are the cost.
fn backward<'r>(
    n: usize,
    s: &[f64],
    grid_rows: &(impl Fn(usize) -> &'r [Row] + Sync),
    split: Option<usize>,
    mode: Split,
    length: f64,
) -> Result<Vec<(f64, f64)>> {
    // k[i] for the grid points `from + i`, down from the last, after which comes `next`.
    let down = |k: &mut [(f64, f64)], from: usize, next: (f64, f64)| -> Result<()> {
        let mut rows = Vec::new();
        let mut next = next;
        let to = from + k.len();
        for (o, i) in k.iter_mut().zip(from..to).rev() {
            interval_rows(s, grid_rows, i, next.0, next.1, &mut rows);
            next = x_range(&rows).ok_or_else(|| {
                PlannerError::Infeasible(format!(
                    "no admissible velocity at s = {:.3} of {length:.3}",
                    s[i]
                ))
            })?;
            *o = next;
        }
        Ok(())
    };
    // The guess of Kⱼ: the pass run back to j from the local bounds WARM_UP points on (from
    // Kₙ = {0} when that is the end); None where it fails.
    let guess_at = |j: usize| -> Option<(f64, f64)> {
        let far = (j + WARM_UP).min(n);
        let start = if far == n {
            (0.0, 0.0)
        } else {
            let f = Folded::of(grid_rows(far))?;
            (f.x_lo.max(0.0), f.x_hi.max(0.0))
        };
        let mut sets = vec![(0.0, 0.0); far - j];
        down(&mut sets, j, start).ok()?;
        let guess = sets[0];
        #[cfg(test)]
        if mode == Split::WrongGuess {
            return Some((guess.0, 0.5 * guess.1));
        }
        Some(guess)
    };
    let mut k = vec![(0.0f64, 0.0f64); n + 1];
    let split = split.filter(|&j| j > 0 && j < n && mode != Split::Never);
    let Some((j, guess)) = split.and_then(|j| Some((j, guess_at(j)?))) else {
        down(&mut k[..n], 0, (0.0, 0.0))?;
        return Ok(k);
    };
    let (lower, upper) = k.split_at_mut(j);
    let (upper_done, lower_done) = rayon::join(
        || down(&mut upper[..n - j], j, (0.0, 0.0)),
        || down(lower, 0, guess),
    );
    upper_done?;
    let truth = upper[0];
    let right = truth.0.to_bits() == guess.0.to_bits() && truth.1.to_bits() == guess.1.to_bits();
    #[cfg(test)]
    tests::GUESSED_RIGHT.with(|g| g.set(Some(right)));
    if right {
        lower_done?;
    } else {
        down(lower, 0, truth)?;
    }
    Ok(k)
}

/// The time-optimal parametrisation of `path` under `limits`, from rest to rest.
///
/// # Errors
/// [`PlannerError::BadLimits`] for limits that do not match the path or are not positive;
/// [`PlannerError::Infeasible`] when no admissible profile exists on the grid.
pub fn parametrize(
    path: &dyn GeometricPath,
    limits: &Limits,
    params: &ToppraParams,
) -> Result<Profile> {
    parametrize_with_caps(path, limits, params, &[])
}

/// [`parametrize`] with extra caps on ṡ at given parameters (`(s, max ṡ)`; each s must be on
/// the grid: a breakpoint of the path), e.g. to pass viewpoints slowly.
///
/// # Errors
/// As [`parametrize`].
pub fn parametrize_with_caps(
    path: &dyn GeometricPath,
    limits: &Limits,
    params: &ToppraParams,
    caps: &[(f64, f64)],
) -> Result<Profile> {
    let windows: Vec<Window> = caps
        .iter()
        .map(|&(s, max_sd)| Window {
            from: s,
            to: s,
            max_sd,
            acceleration: Vec::new(),
        })
        .collect();
    parametrize_with_windows(path, limits, params, &windows)
}

/// A stretch of the path to pass steadily: from `from` to `to` (path parameter), ṡ at most
/// `max_sd`, and each coordinate's acceleration within `acceleration[j]` where that is given
/// and tighter than the limits (empty: the limits alone). A camera passing a viewpoint in
/// such a window is carried level: the body tilts with the horizontal acceleration.
#[derive(Debug, Clone, PartialEq)]
pub struct Window {
    /// Where it starts (path parameter).
    pub from: f64,
    /// Where it ends (path parameter, ≥ `from`; equal for a cap at one point).
    pub to: f64,
    /// The largest ṡ in it.
    pub max_sd: f64,
    /// Per coordinate, the largest |acceleration| in it (∞ or absent: the limits').
    pub acceleration: Vec<f64>,
}

/// [`parametrize`] with [`Window`]s: their constraints hold at every grid point inside them
/// (a window of one point must be on the grid: a breakpoint of the path).
///
/// ```
/// use fruitcount_planner::path::CubicSpline;
/// use fruitcount_planner::toppra::{Limits, ToppraParams, Window, parametrize_with_windows};
/// // 10 m along x; between 4 and 6 m at most 0.5 m/s and 0.2 m/s².
/// let line = CubicSpline::new(&[vec![0.0, 0.0, 0.0, 0.0], vec![10.0, 0.0, 0.0, 0.0]])?;
/// let steady = Window { from: 4.0, to: 6.0, max_sd: 0.5, acceleration: vec![0.2, 0.2, 0.2, 0.2] };
/// let p = parametrize_with_windows(&line, &Limits::icuas24(), &ToppraParams::default(), &[steady])?;
/// let free = fruitcount_planner::toppra::parametrize(&line, &Limits::icuas24(), &ToppraParams::default())?;
/// assert!(p.duration() > free.duration() + 2.0);
/// let (s, sd, sdd) = p.at(p.t[p.s.partition_point(|&s| s < 5.0)]);
/// assert!((s - 5.0).abs() < 0.05 && sd <= 0.5 + 1e-6 && sdd.abs() <= 0.2);
/// # Ok::<(), fruitcount_planner::PlannerError>(())
/// ```
///
/// # Errors
/// As [`parametrize`].
pub fn parametrize_with_windows(
    path: &dyn GeometricPath,
    limits: &Limits,
    params: &ToppraParams,
    windows: &[Window],
) -> Result<Profile> {
    parametrize_split(path, limits, params, windows, Split::AtAView)
}

/// How [`parametrize_split`] runs the backward pass: what tests compare.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Split {
    /// In two halves at the view nearest the middle, with the guess of [`backward`].
    AtAView,
    /// In one piece.
    Never,
    /// In two halves with a guess that is wrong (so the second half is computed again).
    #[cfg(test)]
    WrongGuess,
}

/// The windows that hold at each grid point, in their given order: those with
/// `from − tol ≤ s ≤ to + tol` (a NaN bound holds on its side). On the sorted grid each
/// window holds over a run of points, so a sweep opens and closes the runs instead of testing
/// every window at every point.
struct WindowRuns {
    /// Per window, its run: the first grid index and the one past its last.
    runs: Vec<(usize, usize)>,
    /// The windows by the start of their runs.
    by_start: Vec<usize>,
    started: usize,
    open: Vec<usize>,
}

impl WindowRuns {
    fn new(s: &[f64], windows: &[Window], tol: f64) -> Self {
        let runs: Vec<(usize, usize)> = windows
            .iter()
            .map(|w| {
                let lo = if w.from.is_nan() {
                    0
                } else {
                    s.partition_point(|&v| v < w.from - tol)
                };
                let hi = if w.to.is_nan() {
                    s.len()
                } else {
                    s.partition_point(|&v| v <= w.to + tol)
                };
                (lo, hi.max(lo))
            })
            .collect();
        let mut by_start: Vec<usize> = (0..windows.len()).collect();
        by_start.sort_by_key(|&k| runs[k].0);
        Self {
            runs,
            by_start,
            started: 0,
            open: Vec::new(),
        }
    }

    /// The windows holding at grid point `i`; called with `i` = 0, 1, 2, … in turn.
    fn at(&mut self, i: usize) -> &[usize] {
        while let Some(&k) = self.by_start.get(self.started) {
            if self.runs[k].0 > i {
                break;
            }
            let at = self.open.partition_point(|&o| o < k);
            self.open.insert(at, k);
            self.started += 1;
        }
        let runs = &self.runs;
        self.open.retain(|&k| runs[k].1 > i);
        &self.open
    }
}

fn parametrize_split(
    path: &dyn GeometricPath,
    limits: &Limits,
    params: &ToppraParams,
    windows: &[Window],
    mode: Split,
) -> Result<Profile> {
    let dim = path.dim();
    limits.check(dim)?;
    let length = path.length();
    if !(length.is_finite() && length > 0.0) {
        return Err(PlannerError::BadPath(format!("path length {length}")));
    }
    let uniform = ((length / params.max_step).ceil() as usize)
        .max(params.min_intervals)
        .max(1);
    let mut s: Vec<f64> = (0..=uniform)
        .map(|i| length * i as f64 / uniform as f64)
        .collect();
    s.extend(
        path.breakpoints()
            .into_iter()
            .filter(|b| *b > 0.0 && *b < length),
    );
    s.sort_by(f64::total_cmp);
    let min_gap = length / uniform as f64 * 1e-3;
    s.dedup_by(|b, a| *b - *a < min_gap);
    if let Some(last) = s.last_mut() {
        *last = length;
    }
    let n = s.len() - 1;
    let (mut p, mut dp, mut ddp) = (vec![0.0; dim], vec![0.0; dim], vec![0.0; dim]);
    // The rows of grid point i are all_rows[row_start[i]..row_start[i + 1]].
    let mut all_rows: Vec<Row> = Vec::with_capacity((n + 1) * 3 * dim);
    let mut row_start: Vec<usize> = Vec::with_capacity(n + 2);
    let mut rows = Vec::new();
    let cap_tol = length / uniform as f64 * 1e-3;
    let mut held = WindowRuns::new(&s, windows, cap_tol);
    let mut cursor = 0;
    for (i, &si) in s.iter().enumerate() {
        path.eval_sweep(&mut cursor, si, &mut p, &mut dp, &mut ddp);
        rows_at(&dp, &ddp, limits, params.safety, &mut rows);
        for w in held.at(i).iter().map(|&k| &windows[k]) {
            rows.push(Row {
                a: 0.0,
                b: 1.0,
                c: w.max_sd.max(0.0).powi(2),
            });
            for (j, &a) in w.acceleration.iter().enumerate().take(dim) {
                if a < limits.acceleration[j] {
                    acceleration_rows(dp[j], ddp[j], a.max(0.0) * params.safety, &mut rows);
                }
            }
        }
        row_start.push(all_rows.len());
        all_rows.extend_from_slice(&rows);
    }
    row_start.push(all_rows.len());
    let grid_rows = |i: usize| &all_rows[row_start[i]..row_start[i + 1]];
    // Backward pass: controllable sets, in two halves at once from a view near the middle.
    let k = backward(
        n,
        &s,
        &grid_rows,
        split_point(&s, windows, cap_tol),
        mode,
        length,
    )?;
    let mut with_next = Vec::new();
    if k[0].0 > 1e-9 {
        return Err(PlannerError::Infeasible(
            "the path cannot start at rest".into(),
        ));
    }
    // Forward pass: greedy.
    let mut x = vec![0.0f64; n + 1];
    let mut sdd = vec![0.0f64; n];
    for i in 0..n {
        let delta = s[i + 1] - s[i];
        let (lo, hi) = k[i + 1];
        interval_rows(&s, &grid_rows, i, lo, hi, &mut with_next);
        let u = max_u(&with_next, x[i]).ok_or_else(|| {
            PlannerError::Infeasible(format!("lost controllability at s = {:.3}", s[i]))
        })?;
        let next = (x[i] + 2.0 * delta * u).clamp(lo.max(0.0), hi);
        // The u that lands exactly on the clamped x.
        sdd[i] = (next - x[i]) / (2.0 * delta);
        x[i + 1] = next;
    }
    x[n] = 0.0;
    sdd[n - 1] = (x[n] - x[n - 1]) / (2.0 * (s[n] - s[n - 1]));
    let sd: Vec<f64> = x.iter().map(|v| v.max(0.0).sqrt()).collect();
    let mut t = vec![0.0; n + 1];
    for i in 0..n {
        let v = sd[i] + sd[i + 1];
        if v <= 0.0 {
            return Err(PlannerError::Infeasible(format!(
                "the profile stops inside the path at s = {:.3}",
                s[i]
            )));
        }
        t[i + 1] = t[i] + 2.0 * (s[i + 1] - s[i]) / v;
    }
    Ok(Profile { s, sd, sdd, t })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::path::CubicSpline;
    use std::cell::Cell;

    thread_local! {
        /// Whether the last split backward pass of this thread guessed its split's set.
        pub(super) static GUESSED_RIGHT: Cell<Option<bool>> = const { Cell::new(None) };
    }

    fn bits(p: &Profile) -> Vec<u64> {
        [&p.s, &p.sd, &p.sdd, &p.t]
            .iter()
            .flat_map(|v| v.iter().map(|x| x.to_bits()))
            .collect()
    }

    /// A mission-like route: legs between aisles, with a steady pass at every corner.
    fn route(seed: u64) -> (CubicSpline, Vec<Window>) {
        let mut next = crate::testing::xorshift(seed | 1);
        let points: Vec<Vec<f64>> = (0..12)
            .map(|i| {
                let x = 6.0 * i as f64 + 2.0 * next();
                let y = if i % 2 == 0 { 0.0 } else { 8.0 + 4.0 * next() };
                vec![x, y, 1.5 + 3.0 * next(), 3.0 * next() - 1.5]
            })
            .collect();
        let path = CubicSpline::new(&points).unwrap();
        let knots = path.knots();
        let windows = knots[1..knots.len() - 1]
            .iter()
            .map(|&k| Window {
                from: k - 0.4,
                to: k + 0.4,
                max_sd: 0.5 + 1.5 * next(),
                acceleration: vec![0.5, 0.5, f64::INFINITY, f64::INFINITY],
            })
            .collect();
        (path, windows)
    }

    /// The sweep over the windows' runs gives, at every grid point, the windows that testing
    /// each of them there gives, in the same order: random grids (with repeated points) and
    /// windows that overlap, nest, come in any order, hold at one point, lie off the grid or
    /// have infinite or NaN bounds.
    #[test]
    fn the_windows_held_at_each_grid_point_are_those_a_test_of_each_gives() {
        let mut next = crate::testing::xorshift(0x9E37_79B9_7F4A_7C15);
        let special = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
        for case in 0..400 {
            let n = 1 + (next() * 60.0) as usize;
            let mut s: Vec<f64> = (0..n).map(|_| (next() * 20.0).round() / 2.0).collect();
            s.sort_by(f64::total_cmp);
            let bound = |next: &mut dyn FnMut() -> f64| {
                let u = next();
                if u < 0.05 {
                    special[(next() * 3.0) as usize % 3]
                } else if u < 0.3 {
                    s[(next() * n as f64) as usize % n]
                } else {
                    next() * 12.0 - 1.0
                }
            };
            let windows: Vec<Window> = (0..(next() * 8.0) as usize)
                .map(|_| {
                    let from = bound(&mut next);
                    let to = if next() < 0.2 { from } else { bound(&mut next) };
                    Window {
                        from,
                        to,
                        max_sd: 1.0,
                        acceleration: Vec::new(),
                    }
                })
                .collect();
            let tol = if case % 2 == 0 { 0.0 } else { 1e-3 };
            let mut held = WindowRuns::new(&s, &windows, tol);
            for (i, &si) in s.iter().enumerate() {
                let want: Vec<usize> = (0..windows.len())
                    .filter(|&k| {
                        let w = &windows[k];
                        !(si < w.from - tol || si > w.to + tol)
                    })
                    .collect();
                assert_eq!(held.at(i), &want[..], "case {case}, point {i} at {si}");
            }
        }
    }

    #[test]
    fn the_backward_pass_in_two_halves_is_the_sequential_one_bit_for_bit() {
        let (lim, params) = (Limits::icuas24(), ToppraParams::default());
        let mut right = 0;
        for seed in 1..=12 {
            let (path, windows) = route(seed);
            let one = parametrize_split(&path, &lim, &params, &windows, Split::Never).unwrap();
            GUESSED_RIGHT.with(|g| g.set(None));
            let two = parametrize_split(&path, &lim, &params, &windows, Split::AtAView).unwrap();
            let guessed = GUESSED_RIGHT.with(Cell::get);
            assert!(guessed.is_some(), "seed {seed}: the pass was not split");
            right += usize::from(guessed == Some(true));
            assert_eq!(bits(&two), bits(&one), "seed {seed}");
            GUESSED_RIGHT.with(|g| g.set(None));
            let wrong =
                parametrize_split(&path, &lim, &params, &windows, Split::WrongGuess).unwrap();
            assert_eq!(GUESSED_RIGHT.with(Cell::get), Some(false), "seed {seed}");
            assert_eq!(bits(&wrong), bits(&one), "seed {seed}");
        }
        // The guess is what makes the halves run at once: it holds at most views.
        assert!(right >= 9, "{right} of 12 guessed right");
    }

    #[test]
    fn an_infeasible_path_fails_where_the_sequential_pass_does() {
        // A cap of zero inside the route: no admissible velocity there, the same error either way.
        let (lim, params) = (Limits::icuas24(), ToppraParams::default());
        let (path, mut windows) = route(3);
        let k = windows.len() / 2;
        windows[k].max_sd = 0.0;
        windows[k].acceleration = vec![0.0; 4];
        let one = parametrize_split(&path, &lim, &params, &windows, Split::Never);
        let two = parametrize_split(&path, &lim, &params, &windows, Split::AtAView);
        let wrong = parametrize_split(&path, &lim, &params, &windows, Split::WrongGuess);
        assert_eq!(format!("{two:?}"), format!("{one:?}"));
        assert_eq!(format!("{wrong:?}"), format!("{one:?}"));
    }
}
