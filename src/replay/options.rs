//! What a replay reads and how it counts.

use crate::fusion::FusionParams;
use fruitcount_vision::{Detector, Fruit};

/// What to read and how to count.
#[derive(Debug, Clone)]
pub struct ReplayOptions {
    /// The colour topic (default: the first `sensor_msgs/msg/Image` topic with a colour
    /// encoding).
    pub rgb_topic: Option<String>,
    /// The depth topic (default: the first with a depth encoding).
    pub depth_topic: Option<String>,
    /// Count the colour images alone, without depth (for recordings without a depth camera):
    /// the plant plane from the cards' width, and no colour/depth pairing.
    pub colour_only: bool,
    /// The odometry topic (default: `/red/odometry`, else the only `nav_msgs/msg/Odometry`
    /// topic that is not ground truth).
    pub odom_topic: Option<String>,
    /// The species to count (default: the recording's `/red/plants_beds` species, else all).
    pub fruit: Option<Fruit>,
    /// The detector (its camera is replaced by the recording's `camera_info`).
    pub detector: Detector,
    /// How views are merged.
    pub fusion: FusionParams,
    /// Largest stamp difference of a colour/depth pair, seconds.
    pub pair_tolerance_s: f64,
    /// Keep half-size thumbnails of (at most about 48, evenly spread) frames for
    /// [`contact_sheet`](super::contact_sheet).
    pub thumbnails: bool,
}

impl Default for ReplayOptions {
    fn default() -> Self {
        Self {
            rgb_topic: None,
            depth_topic: None,
            colour_only: false,
            odom_topic: None,
            fruit: None,
            detector: Detector::default(),
            fusion: FusionParams::default(),
            pair_tolerance_s: 0.02,
            thumbnails: false,
        }
    }
}
