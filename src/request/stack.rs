//! `fruitcount mission --ros2`: the project's strategy as a ROS 2 stack.

use super::NodeRequest;
use crate::error::Result;
use crate::eval::Strategy;
use crate::mission::MissionOptions;
use fruitcount_planner::PlanParams;
use fruitcount_sim::Camera;
use fruitcount_sim::camera::ViewParams;

/// A stack as asked for.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StackRequest {
    /// `<Plant> <bed>...` as words or one string; empty for the first valid mission on
    /// `/red/plants_beds`.
    pub mission: Vec<String>,
    /// The DDS domain (default: `ROS_DOMAIN_ID`, else 0).
    pub domain_id: Option<String>,
    /// The camera the world has (its intrinsics fit the viewpoints).
    pub camera: crate::cameras::CameraSource,
}

/// A validated stack, ready to join.
#[derive(Debug)]
pub struct StackJob {
    /// The counter, as `fruitcount node` with `use_sim_time`.
    pub(crate) node: super::NodeJob,
    pub(crate) camera: Camera,
    pub(crate) view: ViewParams,
    pub(crate) plan: PlanParams,
}

impl StackRequest {
    /// Applies every rule.
    ///
    /// ```
    /// use fruitcount::request::StackRequest;
    /// let bad = StackRequest { mission: vec!["Banana".into(), "2".into()], ..Default::default() };
    /// assert!(bad.validate().unwrap_err().to_string().contains("Banana"));
    /// assert!(StackRequest::default().validate()?.mission().is_none());
    /// # Ok::<(), fruitcount::Error>(())
    /// ```
    ///
    /// # Errors
    /// [`crate::Error::Usage`]: a mission that does not parse, a bad domain id, a camera that
    /// is not a valid profile.
    pub fn validate(&self) -> Result<StackJob> {
        let words = self.mission.join(" ");
        let node = NodeRequest {
            domain_id: self.domain_id.clone(),
            use_sim_time: true,
            mission: (!words.trim().is_empty()).then_some(words),
            ..NodeRequest::default()
        }
        .validate()?;
        let mut options = MissionOptions::seeded(0);
        Strategy::Default.apply(&mut options);
        Ok(StackJob {
            node,
            camera: self.camera.profile()?.camera(),
            view: options.view,
            plan: options.plan,
        })
    }
}

impl StackJob {
    /// The mission given on the command line, if any.
    pub fn mission(&self) -> Option<&crate::plan::MissionSpec> {
        self.node.mission.as_ref()
    }
}
