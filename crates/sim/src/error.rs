//! The error type of the sim crate.

use std::path::PathBuf;

impl SimError {
    /// A TOML error as one line: where (line, column), then what (toml's own rendering
    /// spans several lines).
    pub(crate) fn toml(what: &str, text: &str, e: &toml::de::Error) -> Self {
        let message = e.message().replace('\n', " ");
        let message = match e.span() {
            Some(span) => {
                let before = &text[..span.start.min(text.len())];
                let line = before.matches('\n').count() + 1;
                let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
                format!("line {line}, column {column}: {message}")
            }
            None => message,
        };
        SimError::Parse {
            what: what.to_string(),
            message,
        }
    }
}

/// Everything that can go wrong while loading a world, configuring plants or rendering.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A data file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A data file is not valid TOML of the expected shape.
    #[error("{what} is not valid: {message}")]
    Parse {
        /// Which file or text.
        what: String,
        /// The parser's message.
        message: String,
    },
    /// Data that parsed but does not make sense (a bed out of range, a negative size, ...).
    #[error("{what}: {message}")]
    Invalid {
        /// Which file or item.
        what: String,
        /// What is wrong.
        message: String,
    },
    /// A scenario name that is neither built in nor a file.
    #[error("unknown scenario `{name}`: not a built-in scenario ({known}) and not a file")]
    UnknownScenario {
        /// The name given.
        name: String,
        /// The built-in names.
        known: String,
    },
    /// A plant model name that is not in the library.
    #[error("unknown plant model `{name}`")]
    UnknownModel {
        /// The name given.
        name: String,
    },
    /// A bed id outside 1..=27.
    #[error("bed {bed} does not exist: beds are numbered 1..={max}")]
    BadBed {
        /// The id given.
        bed: i64,
        /// The largest bed id.
        max: usize,
    },
    /// A camera pose outside the arena or inside an obstacle.
    #[error("pose ({x:.3}, {y:.3}, {z:.3}) is {why}")]
    BadPose {
        /// Position x.
        x: f64,
        /// Position y.
        y: f64,
        /// Position z.
        z: f64,
        /// Why it is refused.
        why: String,
    },
}

/// The sim crate's result type.
pub type Result<T, E = SimError> = std::result::Result<T, E>;

impl SimError {
    pub(crate) fn invalid(what: impl Into<String>, message: impl Into<String>) -> Self {
        Self::Invalid {
            what: what.into(),
            message: message.into(),
        }
    }
}
