//! fruitcount-planner: viewpoints, a collision-free roadmap around the shelves, the TSP tour
//! and a time-optimal trajectory. It takes obstacles, viewpoints and limits as plain data and
//! knows nothing of the simulator.
//!
//! Built so far: [`tsp`] (exact Held–Karp, and a deterministic local search for larger tours),
//! [`path`] (cubic splines through waypoints) and [`toppra`] (time-optimal parametrisation
//! under per-axis limits). The viewpoints and the roadmap come next (issue "Planner").

pub mod bound;
pub mod choose;
pub mod error;
pub mod path;
pub mod plan;
pub mod roadmap;
pub mod toppra;
pub mod tsp;

pub use error::{PlannerError, Result};
pub use path::{CubicSpline, GeometricPath, Line};
pub use plan::{Plan, PlanParams, Sample, Viewpoint, plan, plan_route, through};
pub use roadmap::{Box3, Rect2, Roadmap};
pub use toppra::{
    Limits, Profile, ToppraParams, Window, parametrize, parametrize_with_caps,
    parametrize_with_windows,
};
pub use tsp::{CostMatrix, Tour, TspParams};

/// What the crate's unit tests share.
#[cfg(test)]
pub(crate) mod testing {
    /// Pseudo-random numbers in 0..1 (xorshift64), the same for the same seed (not 0).
    pub(crate) fn xorshift(mut state: u64) -> impl FnMut() -> f64 {
        move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        }
    }
}
