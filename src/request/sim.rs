//! `fruitcount sim --ros2`: the simulated world served over ROS 2.

use super::node::{dds_options, remap};
use super::{MissionRequest, non_negative};
use crate::error::{Error, Result};
use crate::plan::MissionSpec;
use crate::serve::{SimTopics, TOPIC_NAMES};
use crate::sim::World;
use fruitcount_ros::dds::DdsOptions;
use fruitcount_sim::CameraProfile;
use fruitcount_sim::flight::FlightParams;
use std::time::Duration;

/// A world to serve, as asked for.
#[derive(Debug, Clone, PartialEq)]
pub struct SimRequest {
    /// The world and its mission: words, scenario, seed, disturbances, camera (as for
    /// `mission`; its strategy and outputs do not apply).
    pub world: MissionRequest,
    /// The DDS domain (default: `ROS_DOMAIN_ID`, else 0).
    pub domain_id: Option<String>,
    /// Topic remappings, ROS 2's `from:=to`.
    pub remap: Vec<String>,
    /// Sim time per wall second (1: real time).
    pub rate: f64,
    /// Camera frames per second of sim time (0: no camera).
    pub camera_hz: f64,
    /// Stop after this long (seconds of wall time; default: when the run ends).
    pub duration_s: Option<f64>,
    /// Record everything published and taken as a ROS 2 bag (MCAP).
    pub record: Option<std::path::PathBuf>,
}

impl Default for SimRequest {
    fn default() -> Self {
        Self {
            world: MissionRequest::default(),
            domain_id: None,
            remap: Vec::new(),
            rate: 1.0,
            camera_hz: 30.0,
            duration_s: None,
            record: None,
        }
    }
}

/// A validated world, ready to serve.
#[derive(Debug)]
pub struct SimJob {
    pub(crate) dds: DdsOptions,
    pub(crate) topics: SimTopics,
    pub(crate) world: World,
    pub(crate) spec: MissionSpec,
    pub(crate) camera: CameraProfile,
    pub(crate) flight: FlightParams,
    pub(crate) seed: u64,
    pub(crate) rate: f64,
    pub(crate) camera_hz: f64,
    pub(crate) duration: Option<Duration>,
    pub(crate) record: Option<std::path::PathBuf>,
    pub(crate) faults: fruitcount_sim::faults::Faults,
    /// The project's plan of the mission in this world, s: the per-mission faults fire
    /// within it (as in-process missions draw them within their own plan).
    pub(crate) planned_s: f64,
}

impl SimRequest {
    /// Applies every rule.
    ///
    /// ```
    /// use fruitcount::request::{MissionRequest, SimRequest};
    /// let world = MissionRequest { scenario: Some("eval_4".into()), ..Default::default() };
    /// let job = SimRequest { world: world.clone(), ..Default::default() }.validate()?;
    /// assert_eq!(job.mission().to_string(), "Tomato 2 6 14 16 18 20 24 26");
    /// let fast = SimRequest { world, rate: 0.0, ..Default::default() };
    /// assert!(fast.validate().unwrap_err().to_string().contains("rate"));
    /// # Ok::<(), fruitcount::Error>(())
    /// ```
    ///
    /// # Errors
    /// [`Error::Usage`]: the mission's and world's rules (as `mission`), a rate that is not
    /// positive, a negative camera rate or duration, a bad domain id or remap, a fault
    /// profile that does not load or a fault setting out of range.
    pub fn validate(&self) -> Result<SimJob> {
        let dds = dds_options(self.domain_id.as_deref())?;
        let mut topics = SimTopics::default();
        remap(&self.remap, "world", &TOPIC_NAMES, topics.slots().into())?;
        if !(self.rate.is_finite() && self.rate > 0.0) {
            return Err(Error::Usage(format!(
                "the rate must be a finite number > 0 of sim seconds per wall second, not {}",
                self.rate
            )));
        }
        let camera_hz = non_negative("the camera rate", self.camera_hz)?;
        let duration = self
            .duration_s
            .map(|d| non_negative("the duration", d).map(Duration::from_secs_f64))
            .transpose()?;
        if let Some(path) = &self.record {
            crate::io::check_parent_dir(path)?;
        }
        let mission = self.world.validate()?;
        let world = match mission.world {
            Some(w) => w,
            None => mission.options.world.build(Some(&mission.spec))?,
        };
        let faults = mission.options.faults;
        let planned_s = if faults.is_none() {
            0.0
        } else {
            let camera = mission.options.camera.camera();
            let view = camera.fit_view(&mission.options.view, &world.greenhouse);
            crate::plan::plan_mission(
                &world.greenhouse,
                &camera,
                &mission.spec,
                &view,
                &mission.options.plan_params(&view),
            )?
            .duration_s
        };
        Ok(SimJob {
            dds,
            topics,
            world,
            faults,
            planned_s,
            spec: mission.spec,
            camera: mission.options.camera,
            flight: mission.options.flight,
            seed: mission.options.seed,
            rate: self.rate,
            camera_hz,
            duration,
            record: self.record.clone(),
        })
    }
}

impl SimJob {
    /// The mission served on `/red/plants_beds`.
    pub fn mission(&self) -> &MissionSpec {
        &self.spec
    }

    /// The topics, after remapping.
    pub fn topics(&self) -> &SimTopics {
        &self.topics
    }

    /// The world served.
    pub fn world(&self) -> &World {
        &self.world
    }
}
