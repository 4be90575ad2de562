//! The tour's cost matrix.

use crate::error::{PlannerError, Result};

/// A dense matrix of travel costs between nodes; node 0 is the start.
#[derive(Debug, Clone, PartialEq)]
pub struct CostMatrix {
    n: usize,
    c: Vec<f64>,
    /// The least change of a tour's cost that the searches take for an improvement.
    tolerance: f64,
}

impl CostMatrix {
    /// Wraps `n × n` row-major costs.
    ///
    /// # Errors
    /// [`PlannerError::BadCosts`] when the data is not `n²` long or a cost off the diagonal is
    /// negative or not finite.
    pub fn new(n: usize, c: Vec<f64>) -> Result<Self> {
        if c.len() != n * n {
            return Err(PlannerError::BadCosts(format!(
                "{} values for {n} nodes",
                c.len()
            )));
        }
        for i in 0..n {
            for j in 0..n {
                let v = c[i * n + j];
                if i != j && !(v.is_finite() && v >= 0.0) {
                    return Err(PlannerError::BadCosts(format!("cost {i} → {j} is {v}")));
                }
            }
        }
        // A move's price sums up to six costs, each rounded to half an ulp of the largest: 1e-12
        // of the largest cost is far above that rounding, so a move and its undoing cannot both
        // look improving (with costs of 10⁴ an absolute 1e-12 let two such moves cycle forever).
        let largest = c.iter().fold(1.0f64, |m, &v| m.max(v.abs()));
        Ok(Self {
            n,
            c,
            tolerance: 1e-12 * largest,
        })
    }

    /// The least decrease of a tour's cost that counts as an improvement: 10⁻¹² of the largest
    /// cost (or of 1), well above the rounding of a move's price.
    ///
    /// ```
    /// use fruitcount_planner::tsp::CostMatrix;
    /// let m = CostMatrix::from_fn(3, |i, j| 1e4 * (i + j) as f64)?;
    /// assert_eq!(m.tolerance(), 1e-12 * 3e4);
    /// # Ok::<(), fruitcount_planner::PlannerError>(())
    /// ```
    #[inline]
    pub fn tolerance(&self) -> f64 {
        self.tolerance
    }

    /// Builds the matrix from a cost function (the diagonal is 0).
    ///
    /// # Errors
    /// As [`CostMatrix::new`].
    pub fn from_fn(n: usize, mut f: impl FnMut(usize, usize) -> f64) -> Result<Self> {
        let mut c = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                if i != j {
                    c[i * n + j] = f(i, j);
                }
            }
        }
        Self::new(n, c)
    }

    /// Number of nodes, the start included.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether there is no node at all.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Cost from `i` to `j`.
    #[inline]
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.c[i * self.n + j]
    }

    /// Whether `get(i, j) == get(j, i)` for all pairs (within a relative 1e-12).
    pub fn is_symmetric(&self) -> bool {
        (0..self.n).all(|i| {
            (i + 1..self.n).all(|j| {
                let (a, b) = (self.get(i, j), self.get(j, i));
                (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1.0)
            })
        })
    }
}
