//! fruitcount-vision: image kernels (HSV thresholding, rectangular morphology, median,
//! Euclidean distance transform, connected components) and the paper's HSV + depth fruit
//! detector. It knows nothing of the simulator or the planner.
//!
//! The kernels and the detector are built in the issue "Vision: the paper's fruit detector on
//! fast pure-Rust kernels"; this crate is the workspace's place for them.
