//! Phase 5: what `fruitcount replay` reports, as JSON and as text.

use crate::recording;
use fruitcount_vision::Detection;
use serde::Serialize;
use std::collections::BTreeMap;

/// One counted colour/depth pair.
#[derive(Debug, Clone, Serialize)]
pub struct ReplayFrame {
    /// The colour image's stamp, seconds.
    pub t_s: f64,
    /// Depth stamp minus colour stamp, milliseconds (None: counted without depth).
    pub depth_offset_ms: Option<f64>,
    /// Fruit per counted species.
    pub counts: BTreeMap<&'static str, usize>,
    /// Every detection (optical-frame positions).
    pub detections: Vec<Detection>,
    /// The bed the camera looks at (with odometry).
    pub bed: Option<u8>,
    /// Its side, `west` or `east`.
    pub side: Option<&'static str>,
    /// Detections located in that bed.
    pub in_bed: usize,
    /// Each detection's position in the world, m (null where not located).
    pub world_m: Vec<Option<[f64; 3]>>,
    /// Whether each detection lies in the bed the frame looks at.
    pub detection_in_bed: Vec<bool>,
}

/// The fused count of one bed.
#[derive(Debug, Clone, Serialize)]
pub struct ReplayBed {
    /// The bed.
    pub bed: u8,
    /// Distinct fruit.
    pub count: usize,
    /// Frames that looked at it.
    pub frames: usize,
    /// Views (detections in the bed over those frames).
    pub views: usize,
}

/// Where a damaged file stopped being readable.
#[derive(Debug, Clone, Serialize)]
pub struct Stopped {
    /// What went wrong.
    pub error: String,
    /// Messages read before.
    pub messages: u64,
    /// Bytes of the file read (the reader reads ahead by up to 1 MiB).
    pub bytes_read: u64,
    /// The file's size.
    pub file_bytes: u64,
}

impl std::fmt::Display for Stopped {
    /// `unreadable after N messages (about byte B of S): why`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "unreadable after {} messages (about byte {} of {}): {}",
            self.messages, self.bytes_read, self.file_bytes, self.error
        )
    }
}

/// What `fruitcount replay` reports.
#[derive(Debug, Clone, Serialize)]
pub struct ReplayReport {
    /// The file.
    pub file: String,
    /// The colour topic.
    pub rgb_topic: String,
    /// The depth topic (None: counted colour only).
    pub depth_topic: Option<String>,
    /// The odometry topic, if any.
    pub odom_topic: Option<String>,
    /// The recording's mission (`/red/plants_beds`), if any.
    pub mission: Option<String>,
    /// The species counted.
    pub species: Vec<&'static str>,
    /// Where the intrinsics came from: a `camera_info` topic, or `default` (the ICUAS camera).
    pub camera_info: String,
    /// Where the camera mount came from: `/tf_static`, or `default` (the ICUAS airframe).
    pub camera_mount: String,
    /// Every counted pair, in time order.
    pub frames: Vec<ReplayFrame>,
    /// Colour images without a depth partner, and depth images without a colour one.
    pub unpaired: [usize; 2],
    /// Distinct fruit over the whole recording (with odometry).
    pub count: Option<usize>,
    /// Per bed (with odometry).
    pub per_bed: Vec<ReplayBed>,
    /// Frames without a pose or not looking at a bed (of the mission, when it is known).
    pub frames_not_located: usize,
    /// The count the recording itself reported on `/fruit_count`, if any.
    pub recorded_count: Option<i64>,
    /// Messages read.
    pub messages: u64,
    /// Set when the file could not be read to its end.
    pub stopped: Option<Stopped>,
    /// Thumbnails kept (with [`ReplayOptions::thumbnails`](super::ReplayOptions::thumbnails)), by frame index.
    #[serde(skip)]
    pub thumbnails: Vec<(usize, crate::figure::Thumbnail)>,
}

/// The human report of `fruitcount replay`.
pub fn text_report(r: &ReplayReport) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{}: {} frames ({} colour + {}){}",
        r.file,
        r.frames.len(),
        r.rgb_topic,
        r.depth_topic.as_ref().map_or_else(
            || "no depth: the plane from the cards' width".to_string(),
            |d| format!("{d} depth")
        ),
        r.mission
            .as_ref()
            .map_or(String::new(), |m| format!(", mission `{m}`"))
    );
    let _ = writeln!(
        s,
        "counting {}; camera from {}, mount from {}",
        r.species.join(", "),
        r.camera_info,
        r.camera_mount
    );
    let _ = writeln!(s, "      t (s)  fruit  bed  side  in bed");
    for f in &r.frames {
        let n: usize = f.counts.values().sum();
        let _ = writeln!(
            s,
            "  {:>9.3}  {:>5}  {:>3}  {:>4}  {:>6}",
            f.t_s,
            n,
            f.bed.map_or("-".into(), |b| b.to_string()),
            f.side.unwrap_or("-"),
            if f.bed.is_some() {
                f.in_bed.to_string()
            } else {
                "-".into()
            }
        );
    }
    if r.unpaired != [0, 0] {
        let _ = writeln!(
            s,
            "unpaired: {} colour, {} depth images",
            r.unpaired[0], r.unpaired[1]
        );
    }
    match (&r.count, &r.odom_topic) {
        (Some(c), Some(o)) => {
            let beds: Vec<String> = r
                .per_bed
                .iter()
                .map(|b| format!("{}: {}", b.bed, b.count))
                .collect();
            let _ = writeln!(
                s,
                "count: {c} distinct fruit (located with {o}; per bed {})",
                beds.join(", ")
            );
            if r.frames_not_located > 0 {
                let _ = writeln!(
                    s,
                    "  {} frames not located (no pose, or not looking at a bed of the mission)",
                    r.frames_not_located
                );
            }
        }
        _ => {
            let _ = writeln!(
                s,
                "count: no odometry, so views of one fruit in several frames cannot be merged; per-frame counts above"
            );
        }
    }
    if let Some(c) = r.recorded_count {
        let _ = writeln!(
            s,
            "the recording reported {c} on {}",
            recording::COUNT_TOPIC
        );
    }
    s
}
