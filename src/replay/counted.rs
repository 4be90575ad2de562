//! A counted pair before it is placed, and the thumbnails kept of such pairs.

use crate::plan::MissionSpec;
use fruitcount_vision::{self as vision, Fruit};

/// One counted pair, before it is placed.
pub(super) struct Counted {
    pub(super) thumb: Option<crate::figure::Thumbnail>,
    /// The `camera_info` topic whose intrinsics were used (None: the default camera).
    pub(super) camera_info: Option<String>,
    pub(super) t_ns: u64,
    /// The depth image's stamp less the colour image's (None: counted without depth).
    pub(super) depth_offset_ns: Option<i64>,
    pub(super) frame_id: String,
    pub(super) count: vision::FrameCount,
}

impl Counted {
    /// What is left of a counted frame once it is placed.
    pub(super) fn placeholder() -> Self {
        Self {
            thumb: None,
            camera_info: None,
            t_ns: 0,
            depth_offset_ns: None,
            frame_id: String::new(),
            count: vision::FrameCount::default(),
        }
    }
}

/// The most thumbnails kept; beyond, every other one is dropped.
const MAX_THUMBNAILS: usize = 48;

/// Keeps at most [`MAX_THUMBNAILS`] thumbnails, evenly spread over the frames so far.
pub(super) fn thin_thumbnails(counted: &mut [Counted]) {
    loop {
        let kept: Vec<usize> = (0..counted.len())
            .filter(|&i| counted[i].thumb.is_some())
            .collect();
        if kept.len() <= MAX_THUMBNAILS {
            return;
        }
        for &i in kept.iter().skip(1).step_by(2) {
            counted[i].thumb = None;
        }
    }
}

/// The species of a `/red/plants_beds` text, else all.
pub(super) fn species_of(mission: Option<&str>) -> Vec<Fruit> {
    mission
        .and_then(|t| MissionSpec::parse(t).ok())
        .map_or(Fruit::ALL.to_vec(), |m| {
            vec![crate::count::fruit_of(m.plant)]
        })
}
