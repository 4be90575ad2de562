//! The crate's error type.

use thiserror::Error;

/// Everything the planner can reject.
#[derive(Debug, Error, PartialEq)]
pub enum PlannerError {
    /// A cost matrix whose data does not match its size, or holds a negative or non-finite
    /// cost off the diagonal.
    #[error("cost matrix: {0}")]
    BadCosts(String),
    /// A scene (arena, obstacles, clearance) that cannot be planned in.
    #[error("scene: {0}")]
    BadScene(String),
    /// A point that cannot be reached.
    #[error("unreachable: {0}")]
    Unreachable(String),
    /// A path that cannot be built.
    #[error("path: {0}")]
    BadPath(String),
    /// Limits that are not positive and finite.
    #[error("limits: {0}")]
    BadLimits(String),
    /// No time parametrisation exists under the limits.
    #[error("time parametrisation: {0}")]
    Infeasible(String),
    /// An exact solver asked for more nodes than it can handle in reasonable time and memory.
    #[error("Held-Karp handles at most {max} nodes, got {n}")]
    TooLarge {
        /// Nodes given.
        n: usize,
        /// The most allowed.
        max: usize,
    },
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, PlannerError>;
