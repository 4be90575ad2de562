//! The crate's error type.

use thiserror::Error;

/// Everything that can go wrong in the vision crate. Every variant names the argument and
/// what was expected, so that the Python and CLI layers can pass the message on unchanged.
#[derive(Debug, Error)]
pub enum VisionError {
    /// An image buffer's length does not match its stated dimensions.
    #[error("{name}: expected {expected} values for a {width}x{height} image, got {actual}")]
    BufferSize {
        /// Which argument.
        name: &'static str,
        /// Stated width.
        width: usize,
        /// Stated height.
        height: usize,
        /// Values expected.
        expected: usize,
        /// Values given.
        actual: usize,
    },
    /// Two images that must have the same size do not.
    #[error(
        "{name}: size {actual_w}x{actual_h} does not match the colour image's {width}x{height}"
    )]
    SizeMismatch {
        /// Which argument.
        name: &'static str,
        /// Expected width.
        width: usize,
        /// Expected height.
        height: usize,
        /// Actual width.
        actual_w: usize,
        /// Actual height.
        actual_h: usize,
    },
    /// An image with no pixels.
    #[error("{name}: the image is empty ({width}x{height})")]
    Empty {
        /// Which argument.
        name: &'static str,
        /// Width.
        width: usize,
        /// Height.
        height: usize,
    },
    /// A fruit name that is not tomato, pepper or eggplant.
    #[error("unknown fruit {0:?}: expected tomato, pepper or eggplant")]
    UnknownFruit(String),
    /// A parameter outside its valid range.
    #[error("parameter {name}: {message}")]
    BadParam {
        /// The field of `Params`.
        name: &'static str,
        /// What is wrong.
        message: String,
    },
    /// A parameter file that does not parse.
    #[error("detector parameters: {0}")]
    ParamsFile(String),
    /// Labelled photos that cannot be calibrated on.
    #[error("calibration: {0}")]
    Calibration(String),
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, VisionError>;
