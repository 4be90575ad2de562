//! Geometric paths `p(s)` in n dimensions with their first and second derivatives, the input of
//! the time parametrisation.
//!
//! [`CubicSpline`]: the natural cubic spline through waypoints, each coordinate a C² piecewise
//! cubic of the chord-length parameter (s advances by the Euclidean distance between
//! consecutive waypoints over all coordinates, a yaw in radians counting as metres, so that a
//! turn on the spot still advances the parameter and keeps p″ bounded). Solved with the
//! tridiagonal (Thomas) algorithm, O(waypoints) per coordinate.

use crate::error::{PlannerError, Result};

/// A path parametrised by `s ∈ [0, length()]`.
pub trait GeometricPath {
    /// Number of coordinates.
    fn dim(&self) -> usize;
    /// End of the parameter range.
    fn length(&self) -> f64;
    /// Writes p(s), p′(s) and p″(s) (each `dim()` long).
    fn eval(&self, s: f64, p: &mut [f64], dp: &mut [f64], ddp: &mut [f64]);
    /// Parameters where the path's pieces join (p‴ jumps there, and |p″| of a cubic spline
    /// peaks there): the time parametrisation puts grid points on them.
    fn breakpoints(&self) -> Vec<f64> {
        Vec::new()
    }
    /// [`eval`](Self::eval) for parameters met mostly in increasing order (a sweep along the
    /// path): `cursor` is the path's own note of where the last call was (start it at 0), so a
    /// piecewise path finds the next piece in O(1) instead of searching. The values are
    /// exactly `eval`'s.
    fn eval_sweep(
        &self,
        cursor: &mut usize,
        s: f64,
        p: &mut [f64],
        dp: &mut [f64],
        ddp: &mut [f64],
    ) {
        let _ = cursor;
        self.eval(s, p, dp, ddp);
    }
}

/// A straight segment from `a` to `b`, parametrised by arc length.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    a: Vec<f64>,
    dir: Vec<f64>,
    len: f64,
}

impl Line {
    /// The segment from `a` to `b` (same dimension, distinct points).
    ///
    /// # Errors
    /// [`PlannerError::BadPath`] for different dimensions or coincident points.
    pub fn new(a: &[f64], b: &[f64]) -> Result<Self> {
        if a.len() != b.len() || a.is_empty() {
            return Err(PlannerError::BadPath(
                "the two ends have different dimensions".into(),
            ));
        }
        let len = a
            .iter()
            .zip(b)
            .map(|(x, y)| (y - x).powi(2))
            .sum::<f64>()
            .sqrt();
        if !(len.is_finite() && len > 0.0) {
            return Err(PlannerError::BadPath(
                "a segment needs two distinct finite ends".into(),
            ));
        }
        let dir = a.iter().zip(b).map(|(x, y)| (y - x) / len).collect();
        Ok(Self {
            a: a.to_vec(),
            dir,
            len,
        })
    }
}

impl GeometricPath for Line {
    fn dim(&self) -> usize {
        self.a.len()
    }

    fn length(&self) -> f64 {
        self.len
    }

    fn eval(&self, s: f64, p: &mut [f64], dp: &mut [f64], ddp: &mut [f64]) {
        for i in 0..self.a.len() {
            p[i] = self.a[i] + self.dir[i] * s;
            dp[i] = self.dir[i];
            ddp[i] = 0.0;
        }
    }
}

/// The natural cubic spline through waypoints (see the module header).
#[derive(Debug, Clone, PartialEq)]
pub struct CubicSpline {
    /// Parameter at each waypoint.
    knots: Vec<f64>,
    /// Per coordinate, per waypoint: value and second derivative.
    values: Vec<Vec<f64>>,
    second: Vec<Vec<f64>>,
}

impl CubicSpline {
    /// Through `waypoints` (each the same dimension ≥ 1; at least two; consecutive ones
    /// distinct).
    ///
    /// # Errors
    /// [`PlannerError::BadPath`] otherwise.
    pub fn new(waypoints: &[Vec<f64>]) -> Result<Self> {
        if waypoints.len() < 2 {
            return Err(PlannerError::BadPath(
                "a path needs at least two waypoints".into(),
            ));
        }
        let dim = waypoints[0].len();
        if dim == 0
            || waypoints
                .iter()
                .any(|w| w.len() != dim || w.iter().any(|v| !v.is_finite()))
        {
            return Err(PlannerError::BadPath(
                "waypoints of one dimension and finite values".into(),
            ));
        }
        let metric = dim;
        let mut knots = vec![0.0];
        for (k, w) in waypoints.windows(2).enumerate() {
            let d = (0..metric)
                .map(|i| (w[1][i] - w[0][i]).powi(2))
                .sum::<f64>()
                .sqrt();
            if d <= 1e-9 {
                return Err(PlannerError::BadPath(format!(
                    "waypoints {k} and {} coincide at {:?}",
                    k + 1,
                    &w[0][..metric]
                )));
            }
            knots.push(knots[knots.len() - 1] + d);
        }
        let values: Vec<Vec<f64>> = (0..dim)
            .map(|i| waypoints.iter().map(|w| w[i]).collect())
            .collect();
        let second = values
            .iter()
            .map(|y| natural_second_derivatives(&knots, y))
            .collect();
        Ok(Self {
            knots,
            values,
            second,
        })
    }

    /// The parameter of each waypoint.
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }
}

/// Second derivatives of the natural cubic spline through (x, y): tridiagonal system, Thomas.
fn natural_second_derivatives(x: &[f64], y: &[f64]) -> Vec<f64> {
    let n = x.len();
    let mut m = vec![0.0; n];
    if n < 3 {
        return m;
    }
    // Interior equations i = 1..n-1: h_{i-1} m_{i-1} + 2(h_{i-1}+h_i) m_i + h_i m_{i+1} = r_i.
    let h: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
    let k = n - 2;
    let mut diag = vec![0.0; k];
    let mut rhs = vec![0.0; k];
    for j in 0..k {
        let i = j + 1;
        diag[j] = 2.0 * (h[i - 1] + h[i]);
        rhs[j] = 6.0 * ((y[i + 1] - y[i]) / h[i] - (y[i] - y[i - 1]) / h[i - 1]);
    }
    for j in 1..k {
        let w = h[j] / diag[j - 1];
        diag[j] -= w * h[j];
        rhs[j] -= w * rhs[j - 1];
    }
    m[k] = rhs[k - 1] / diag[k - 1];
    for j in (0..k - 1).rev() {
        m[j + 1] = (rhs[j] - h[j + 1] * m[j + 2]) / diag[j];
    }
    m
}

impl GeometricPath for CubicSpline {
    fn dim(&self) -> usize {
        self.values.len()
    }

    fn length(&self) -> f64 {
        self.knots[self.knots.len() - 1]
    }

    fn eval(&self, s: f64, p: &mut [f64], dp: &mut [f64], ddp: &mut [f64]) {
        let s = s.clamp(0.0, self.length());
        self.eval_piece(interval_of(&self.knots, s), s, p, dp, ddp);
    }

    fn eval_sweep(
        &self,
        cursor: &mut usize,
        s: f64,
        p: &mut [f64],
        dp: &mut [f64],
        ddp: &mut [f64],
    ) {
        let s = s.clamp(0.0, self.length());
        self.eval_piece(interval_from(&self.knots, cursor, s), s, p, dp, ddp);
    }

    fn breakpoints(&self) -> Vec<f64> {
        self.knots.clone()
    }
}

/// The interval of the increasing `xs` that holds `x`: the last index whose value is at or
/// before `x`, and at most `xs.len() - 2` (the last interval holds the last value too).
pub(crate) fn interval_of(xs: &[f64], x: f64) -> usize {
    let last = xs.len().saturating_sub(2);
    match xs.binary_search_by(|v| v.total_cmp(&x)) {
        Ok(i) => i.min(last),
        Err(i) => i.saturating_sub(1).min(last),
    }
}

/// [`interval_of`] for a sweep: from the interval of the last call (`cursor`, updated) it
/// walks on while `x` is at or after it, in O(1) per step of an increasing sweep, and searches
/// otherwise. The result is exactly `interval_of`'s.
pub(crate) fn interval_from(xs: &[f64], cursor: &mut usize, x: f64) -> usize {
    let last = xs.len().saturating_sub(2);
    let mut i = *cursor;
    if i <= last && xs[i] <= x {
        while i < last && xs[i + 1] <= x {
            i += 1;
        }
    } else {
        i = interval_of(xs, x);
    }
    *cursor = i;
    i
}

impl CubicSpline {
    fn eval_piece(&self, seg: usize, s: f64, p: &mut [f64], dp: &mut [f64], ddp: &mut [f64]) {
        let (x0, x1) = (self.knots[seg], self.knots[seg + 1]);
        let h = x1 - x0;
        let (a, b) = ((x1 - s) / h, (s - x0) / h);
        for i in 0..self.values.len() {
            let (y0, y1) = (self.values[i][seg], self.values[i][seg + 1]);
            let (m0, m1) = (self.second[i][seg], self.second[i][seg + 1]);
            p[i] = a * y0 + b * y1 + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * h * h / 6.0;
            dp[i] = (y1 - y0) / h + ((1.0 - 3.0 * a * a) * m0 + (3.0 * b * b - 1.0) * m1) * h / 6.0;
            ddp[i] = a * m0 + b * m1;
        }
    }
}
