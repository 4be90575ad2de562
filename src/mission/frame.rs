//! One frame of a mission: where it was taken from, what the detector found, and where those
//! fruit are in the world.

use super::check::FrameProblem;
use fruitcount_sim::camera::AisleSide;
use fruitcount_sim::flight::UavState;
use fruitcount_sim::{BedId, Frame};
use fruitcount_vision::Detection;
use serde::Serialize;

/// A fruit located in the world from one frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Located {
    /// Index of the detection in its frame's detections.
    pub detection: usize,
    /// World position (from the odometry pose), m.
    pub world: [f64; 3],
    /// Whether it lies in the viewed bed's plant volume (counted) or not (dropped).
    pub in_bed: bool,
    /// Index in the other side's frame of the detection it was merged with.
    pub merged_with: Option<usize>,
}

/// One frame of the mission.
#[derive(Debug, Clone)]
pub struct MissionFrame {
    /// The viewpoint's label (`bed 8 west`).
    pub label: String,
    /// The bed viewed.
    pub bed: BedId,
    /// The side it is viewed from.
    pub side: AisleSide,
    /// The true state when it was taken.
    pub truth: UavState,
    /// What the UAV believed its state was at the frame's stamp.
    pub odometry: UavState,
    /// 0 for the view's first frame, then 1, 2, ... for its recaptures.
    pub attempt: usize,
    /// The frame's stamp, s.
    pub stamp_s: f64,
    /// How long the UAV stopped at the view for it, s (pushed off the view, it waits).
    pub waited_s: f64,
    /// Why the frame cannot be counted (it is then recaptured), or None.
    pub problem: Option<FrameProblem>,
    /// The detector's output (the mission's species).
    pub detections: Vec<Detection>,
    /// The detections located in the world.
    pub located: Vec<Located>,
    /// The delivered frame, if [`MissionOptions::keep_images`](super::MissionOptions::keep_images)
    /// and one with its depth arrived.
    pub image: Option<Frame>,
}
