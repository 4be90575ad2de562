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

/// What kind of failure an [`Error`] is, for the front ends: the command line's exit code and
/// Python's exception class follow from it, in one place each.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// The user's input does not make sense (exit 2; `ValueError`).
    Usage,
    /// A file or folder that does not exist (exit 1; `FileNotFoundError`).
    NotFound,
    /// A file or folder that may not be read or written (exit 1; `PermissionError`).
    PermissionDenied,
    /// Another failure of the system: a full disk, a broken pipe (exit 1; `OSError`).
    Io,
    /// Not the user's doing: a bug, a failed figure (exit 1; `RuntimeError`).
    Internal,
}

/// A DDS failure (joining the domain, a reader, a writer) as the usage error it is shown as:
/// a bad domain, no sockets.
pub(crate) fn dds_error(e: fruitcount_ros::dds::DdsError) -> Error {
    Error::Usage(format!("ROS 2: {e}"))
}

impl Error {
    /// The kind of failure.
    pub fn kind(&self) -> ErrorKind {
        let io = match self {
            Error::Io { source, .. }
            | Error::Bag(fruitcount_ros::BagError::Io { source, .. })
            | Error::Sim(fruitcount_sim::SimError::Io { source, .. }) => Some(source.kind()),
            _ => None,
        };
        match (io, self) {
            (Some(std::io::ErrorKind::NotFound), _) => ErrorKind::NotFound,
            (Some(std::io::ErrorKind::PermissionDenied), _) => ErrorKind::PermissionDenied,
            (Some(_), _) => ErrorKind::Io,
            (None, Error::Internal(_) | Error::Figure(_)) => ErrorKind::Internal,
            (None, _) => ErrorKind::Usage,
        }
    }

    /// Whether the error is the user's input (exit code 2) rather than the system's (1).
    pub fn is_usage(&self) -> bool {
        self.kind() == ErrorKind::Usage
    }

    /// An [`Error::Internal`] from its cause.
    pub fn internal(cause: impl std::fmt::Display) -> Self {
        Error::Internal(cause.to_string())
    }

    /// An [`Error::Io`] writing `path`.
    pub fn write(path: &std::path::Path, source: std::io::Error) -> Self {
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
