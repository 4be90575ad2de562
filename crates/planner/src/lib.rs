//! fruitcount-planner: viewpoints, a collision-free roadmap around the shelves, the TSP tour
//! and a time-optimal trajectory. It takes obstacles, viewpoints and limits as plain data and
//! knows nothing of the simulator.
//!
//! Built so far: [`tsp`] (exact Held–Karp, and a deterministic local search for larger tours).
//! The viewpoints, the roadmap and the time parametrisation come next (issue "Planner").

pub mod error;
pub mod tsp;

pub use error::{PlannerError, Result};
pub use tsp::{CostMatrix, Tour, TspParams};
