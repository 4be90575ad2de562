//! The error type of the root package.

use std::path::PathBuf;

/// Everything a mission, a render or a file operation can fail with.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// From the world, the configuration or the renderer.
    #[error(transparent)]
    Sim(#[from] fruitcount_sim::SimError),
    /// From the detector (bad images or parameters).
    #[error(transparent)]
    Vision(#[from] fruitcount_vision::VisionError),
    /// From the planner (unreachable viewpoints, infeasible limits).
    #[error(transparent)]
    Planner(#[from] fruitcount_planner::PlannerError),
    /// From a ROS 2 bag (MCAP) being read or written.
    #[error(transparent)]
    Bag(#[from] fruitcount_ros::BagError),
    /// A file could not be read or written.
    #[error("cannot {action} {path}: {source}")]
    Io {
        /// `read` or `write`.
        action: &'static str,
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A file that exists but does not hold what it should.
    #[error("{path}: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A figure could not be drawn.
    #[error("cannot draw the figure: {0}")]
    Figure(String),
    /// An argument that does not make sense (the user's input: exit code 2).
    #[error("{0}")]
    Usage(String),
    /// A failure that is not the user's: a bug, a panicked worker, a failed serialisation
    /// (exit code 1).
    #[error("internal error: {0}")]
    Internal(String),
}

impl Error {
    /// Whether the error is the user's input (exit code 2) rather than the system's (1).
    pub fn is_usage(&self) -> bool {
        !matches!(
            self,
            Error::Io { .. }
                | Error::Figure(_)
                | Error::Internal(_)
                | Error::Bag(fruitcount_ros::BagError::Io { .. })
        )
    }

    /// An [`Error::Internal`] from its cause.
    pub fn internal(cause: impl std::fmt::Display) -> Self {
        Error::Internal(cause.to_string())
    }

    pub(crate) fn write(path: &std::path::Path, source: std::io::Error) -> Self {
        Error::Io {
            action: "write",
            path: path.to_path_buf(),
            source,
        }
    }

    pub(crate) fn read(path: &std::path::Path, source: std::io::Error) -> Self {
        Error::Io {
            action: "read",
            path: path.to_path_buf(),
            source,
        }
    }
}

/// The root package's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// `value` as one line of JSON.
///
/// # Errors
/// [`Error::Internal`]: the project's reports always serialise.
pub fn to_json<T: serde::Serialize + ?Sized>(value: &T) -> Result<String> {
    serde_json::to_string(value).map_err(Error::internal)
}
