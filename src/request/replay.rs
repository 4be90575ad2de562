//! `fruitcount replay` and `replay()`: count fruit in a ROS 2 recording.

use super::{non_negative, parse_fruit};
use crate::error::Result;
use crate::replay::{self, ReplayOptions, ReplayReport};
use std::path::PathBuf;

/// A replay as asked for.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayRequest {
    /// The recording (.mcap).
    pub file: PathBuf,
    /// The colour topic (default: the first colour image topic).
    pub rgb_topic: Option<String>,
    /// The depth topic (default: the first depth image topic).
    pub depth_topic: Option<String>,
    /// Count the colour images alone, without depth (a recording without a depth camera).
    pub no_depth: bool,
    /// The odometry topic (default: /red/odometry, else the only one).
    pub odom_topic: Option<String>,
    /// Count only this fruit (default: the recording's mission, else all three).
    pub fruit: Option<String>,
    /// The detector's parameters.
    pub params: crate::count::ParamsSource,
    /// Largest stamp difference of a colour/depth pair, seconds.
    pub pair_tolerance_s: f64,
    /// Draw the frames with their detections (PNG).
    pub sheet: Option<PathBuf>,
}

impl Default for ReplayRequest {
    fn default() -> Self {
        Self {
            file: PathBuf::new(),
            rgb_topic: None,
            depth_topic: None,
            no_depth: false,
            odom_topic: None,
            fruit: None,
            params: crate::count::ParamsSource::Default,
            pair_tolerance_s: ReplayOptions::default().pair_tolerance_s,
            sheet: None,
        }
    }
}

/// A validated replay.
#[derive(Debug)]
pub struct ReplayJob {
    file: PathBuf,
    options: ReplayOptions,
    sheet: Option<PathBuf>,
}

impl ReplayRequest {
    /// Applies every rule (the recording itself is read by [`ReplayJob::run`]).
    ///
    /// # Errors
    /// [`Error::Usage`](crate::Error::Usage): a depth topic with `no_depth`, an unknown fruit,
    /// a negative tolerance; a
    /// parameter file that does not load; a sheet's folder that does not exist.
    pub fn validate(&self) -> Result<ReplayJob> {
        if self.no_depth && self.depth_topic.is_some() {
            return Err(crate::Error::Usage(
                "give a depth topic or count without depth, not both".into(),
            ));
        }
        let fruit = parse_fruit(self.fruit.as_deref())?;
        let pair_tolerance_s = non_negative("the pair tolerance", self.pair_tolerance_s)?;
        let detector = self.params.detector()?;
        if let Some(path) = &self.sheet {
            crate::io::check_parent_dir(path)?;
        }
        Ok(ReplayJob {
            file: self.file.clone(),
            options: ReplayOptions {
                rgb_topic: self.rgb_topic.clone(),
                depth_topic: self.depth_topic.clone(),
                colour_only: self.no_depth,
                odom_topic: self.odom_topic.clone(),
                fruit,
                detector,
                pair_tolerance_s,
                thumbnails: self.sheet.is_some(),
                ..ReplayOptions::default()
            },
            sheet: self.sheet.clone(),
        })
    }
}

impl ReplayJob {
    /// The recording's file.
    pub fn file(&self) -> &std::path::Path {
        &self.file
    }

    /// Reads the recording, counts, and draws the sheet asked for. A recording that stops
    /// early (truncated, damaged) gives the report of what was read, with
    /// [`ReplayReport::stopped`] saying where and why.
    ///
    /// # Errors
    /// A file that cannot be opened or is not a recording; the sheet's write failures.
    pub fn run(&self) -> Result<ReplayReport> {
        let report = replay::replay(&self.file, &self.options)?;
        if let Some(path) = &self.sheet {
            replay::write_sheet(&report, path)?;
        }
        Ok(report)
    }
}
