//! fruitcount-vision: fast pure-Rust image kernels and the paper's HSV + depth fruit detector.
//!
//! Kernels, each in its own module, each generic over the image size:
//! - [`hsv`]: RGB → HSV bit-identical to OpenCV's 8-bit conversion, fused with range
//!   thresholds (one pass, several masks);
//! - [`morphology`]: rectangular dilation and erosion in O(1) per pixel (van Herk / Gil–Werman);
//! - [`median`]: median filters for masks (box count) and 8-bit images;
//! - [`distance`]: exact Euclidean distance transform (Felzenszwalb–Huttenlocher);
//! - [`components`]: 8-connected component labelling with stats;
//! - [`bits`]: bit-packed masks (64 pixels per word) and the bed region's dilation, median
//!   and runs on them.
//!
//! The [`Detector`] composes them into the pipeline of Szolc et al. (ICUAS 2024) with every
//! threshold in [`Params`]. It knows nothing of the simulator or the planner: it takes a
//! [`Frame`] (a colour image and, when there is one, a depth image in metres) and camera
//! intrinsics.

pub mod bits;
pub mod calibrate;
pub mod components;
pub mod detector;

pub mod distance;
pub mod error;
pub mod hsv;
pub mod image;
pub mod median;
pub mod morphology;
pub mod scratch;
pub mod simd;

pub use detector::{
    DepthView, Detection, Detector, EmptyReason, Frame, FrameCount, Fruit, Intrinsics, Params,
    PlaneSource, Scene,
};
pub use error::{Result, VisionError};
pub use image::{ChannelOrder, Image, Mask, Rect, RgbView};
