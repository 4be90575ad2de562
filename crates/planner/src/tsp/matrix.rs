//! The tour's cost matrix.

use crate::error::{PlannerError, Result};

/// A dense matrix of travel costs between nodes; node 0 is the start.
#[derive(Debug, Clone, PartialEq)]
pub struct CostMatrix {
    n: usize,
    c: Vec<f64>,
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
        Ok(Self { n, c })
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
