//! `fruitcount mission` and `run_mission`: one mission in the simulator.

use super::non_negative;
use crate::error::{Error, Result};
use crate::eval::Strategy;
use crate::mission::{self, Mission, MissionOptions};
use crate::plan::MissionSpec;
use crate::recording::RecordingSummary;
use std::path::PathBuf;

/// A mission as asked for.
#[derive(Debug, Clone, PartialEq)]
pub struct MissionRequest {
    /// `<Plant> <bed>...` as words or one string; empty for a scenario's own mission.
    pub mission: Vec<String>,
    /// A built-in scenario or a scenario file, instead of a random configuration.
    pub scenario: Option<String>,
    /// Procedurally generated plants (seeded by `seed`) instead of the 22 ICUAS models.
    pub procedural: bool,
    /// How the seeded world is made: a generator name (`organisers`, `uniform`) or an
    /// organisers-generator file; `None`: the organisers-like world.
    pub world: Option<String>,
    /// The seed of the generated world (without a scenario), the image noise and the
    /// disturbances.
    pub seed: u64,
    /// Wind gusts, the standard deviation of the gust force, newtons.
    pub wind_n: f64,
    /// Odometry noise, the standard deviation of the position error, metres.
    pub odometry_noise_m: f64,
    /// `default` or `paper`.
    pub strategy: String,
    /// The camera: its sensor and its effects on the frames.
    pub camera: crate::cameras::CameraSource,
    /// A fault profile (TOML) to inject.
    pub faults: Option<PathBuf>,
    /// Faults over it, `kind=rate` or `kind.key=value` (`frame_drop=0.5`).
    pub fault: Vec<String>,
    /// Also write the mission as a ROS 2 bag (MCAP).
    pub record: Option<PathBuf>,
    /// Also write the 50 Hz flight as CSV.
    pub trace: Option<PathBuf>,
    /// Also draw the flight (PNG).
    pub plot: Option<PathBuf>,
    /// Fly-through capture: the camera's frames at this rate along the whole flight besides
    /// the views', Hz (0: the views' alone; [`MissionOptions::stream_hz`]).
    pub stream_hz: f64,
}

impl Default for MissionRequest {
    fn default() -> Self {
        Self {
            mission: Vec::new(),
            scenario: None,
            procedural: false,
            world: None,
            seed: 0,
            wind_n: 0.0,
            odometry_noise_m: 0.0,
            strategy: Strategy::Default.name().into(),
            camera: crate::cameras::CameraSource::Ideal,
            faults: None,
            fault: Vec::new(),
            record: None,
            trace: None,
            plot: None,
            stream_hz: 0.0,
        }
    }
}

/// A validated mission, ready to fly.
#[derive(Debug)]
pub struct MissionJob {
    /// The mission.
    pub spec: MissionSpec,
    /// The world, when reading the scenario's own mission already built it.
    pub(crate) world: Option<crate::sim::World>,
    /// Everything the mission is configured with.
    pub options: MissionOptions,
    record: Option<PathBuf>,
    trace: Option<PathBuf>,
    plot: Option<PathBuf>,
}

/// A flown mission and what was written beside it.
#[derive(Debug)]
pub struct MissionDone {
    /// The mission, its report and its flight.
    pub mission: Mission,
    /// Wall time of the flight, seconds (planning, physics, rendering and counting).
    pub wall_s: f64,
    /// The recording, when one was asked for.
    pub recording: Option<RecordingSummary>,
}

impl MissionRequest {
    /// Applies every rule.
    ///
    /// # Errors
    /// [`Error::Usage`]: no mission and no scenario with one of its own, a mission that does not
    /// parse, a scenario with procedural plants, negative or non-finite disturbances, an
    /// unknown strategy, a camera that is not a valid profile; [`Error::Io`] when a recording's folder does not exist.
    pub fn validate(&self) -> Result<MissionJob> {
        let (spec, world) = if self.mission.iter().all(|w| w.trim().is_empty()) {
            let (spec, world) = scenario_mission(self.scenario.as_deref())?;
            (spec, Some(world))
        } else {
            (mission::parse_words(&self.mission)?, None)
        };
        let wind = non_negative("the wind", self.wind_n)?;
        let odometry = non_negative("the odometry noise", self.odometry_noise_m)?;
        let strategy: Strategy = self.strategy.parse()?;
        let mut options = MissionOptions::of_choices(
            self.scenario.as_deref(),
            self.procedural,
            self.world.as_deref(),
            self.seed,
            wind,
            odometry,
        )?;
        strategy.apply(&mut options);
        options.camera = self.camera.profile()?;
        options.faults = super::faults_of(self.faults.as_deref(), &self.fault)?;
        mission::check_stream_hz(self.stream_hz)
            .map_err(|e| Error::Usage(format!("the stream's rate {e}")))?;
        options.stream_hz = self.stream_hz;
        if let Some(path) = &self.record {
            crate::io::check_parent_dir(path)?;
            options.keep_images = true;
        }
        Ok(MissionJob {
            spec,
            world,
            options,
            record: self.record.clone(),
            trace: self.trace.clone(),
            plot: self.plot.clone(),
        })
    }
}

impl MissionJob {
    /// Flies the mission, then writes the trace, the plot and the recording asked for.
    ///
    /// # Errors
    /// The mission's failures; the outputs' write failures.
    pub fn run(self) -> Result<MissionDone> {
        let started = std::time::Instant::now();
        let m = match self.world {
            Some(world) => mission::fly_mission(&self.spec, world, &self.options)?,
            None => mission::run_mission(&self.spec, &self.options)?,
        };
        let wall_s = started.elapsed().as_secs_f64();
        if let Some(path) = &self.trace {
            crate::io::write_text(path, &mission::trace_csv(&m.flight))?;
        }
        if let Some(path) = &self.plot {
            crate::figure::write_png(path, &crate::figure::mission_svg(&m)?)?;
        }
        let recording = match &self.record {
            Some(path) => Some(crate::recording::write(&m, path)?),
            None => None,
        };
        Ok(MissionDone {
            mission: m,
            wall_s,
            recording,
        })
    }
}

/// The mission a scenario carries, for a mission asked without words, and the scenario's world.
fn scenario_mission(scenario: Option<&str>) -> Result<(MissionSpec, crate::sim::World)> {
    let usage = "no mission: give `<Plant> <bed>...`, e.g. `Tomato 2 3 8`, or a --scenario with a mission of its own";
    let Some(name) = scenario else {
        return Err(Error::Usage(usage.into()));
    };
    let world = crate::sim::World::scenario(name)?;
    let m = world.config.mission.clone().ok_or_else(|| {
        Error::Usage(format!(
            "{usage} (scenario {name} has no mission of its own)"
        ))
    })?;
    let spec = MissionSpec {
        plant: m.plant,
        beds: m.beds,
    };
    Ok((spec, world))
}
