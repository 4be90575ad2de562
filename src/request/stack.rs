//! `fruitcount mission --ros2`: the project's strategy as a ROS 2 stack.

use super::NodeRequest;
use super::node::remap;
use crate::error::Result;
use crate::eval::Strategy;
use crate::mission::MissionOptions;
use crate::node::NodeTopics;
use crate::serve::stack::{STACK_TOPIC_NAMES, StackTopics};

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
    /// Topic remappings, ROS 2's `from:=to`: the stack's own topics and its counter's.
    pub remap: Vec<String>,
    /// Record what the stack and its counter take and send into this ROS 2 bag (MCAP).
    pub record: Option<std::path::PathBuf>,
}

/// A validated stack, ready to join.
#[derive(Debug)]
pub struct StackJob {
    /// The counter, as `fruitcount node` with `use_sim_time`.
    pub(crate) node: super::NodeJob,
    /// The default strategy's options with the stack's camera (its views, their pass speed).
    pub(crate) options: MissionOptions,
    pub(crate) topics: StackTopics,
}

impl StackRequest {
    /// Applies every rule.
    ///
    /// ```
    /// use fruitcount::request::StackRequest;
    /// let bad = StackRequest { mission: vec!["Banana".into(), "2".into()], ..Default::default() };
    /// assert!(bad.validate().unwrap_err().to_string().contains("Banana"));
    /// assert!(StackRequest::default().validate()?.mission().is_none());
    /// // Remapping reaches the stack's own topics and its counter's.
    /// let job = StackRequest {
    ///     remap: vec![
    ///         "/red/tracker/input_trajectory:=/team/trajectory".into(),
    ///         "/red/odometry:=/team/odom".into(),
    ///     ],
    ///     ..Default::default()
    /// }
    /// .validate()?;
    /// assert_eq!(job.topics().trajectory, "/team/trajectory");
    /// assert_eq!(job.node().topics().odometry, "/team/odom");
    /// let err = StackRequest { remap: vec!["/cam:=/x".into()], ..Default::default() }.validate();
    /// assert!(err.unwrap_err().to_string().contains("/red/tracker/status"));
    /// # Ok::<(), fruitcount::Error>(())
    /// ```
    ///
    /// # Errors
    /// [`crate::Error::Usage`]: a mission that does not parse, a bad domain id, a camera that
    /// is not a valid profile, a remap that is not `from:=to` or names a topic neither the
    /// stack nor its counter has, a recording whose folder does not exist.
    pub fn validate(&self) -> Result<StackJob> {
        let words = self.mission.join(" ");
        // Each rule goes to who has its topic: the stack, or else its counter.
        let mut names: Vec<&str> = STACK_TOPIC_NAMES.to_vec();
        names.extend(crate::node::TOPIC_NAMES);
        let (mut own, mut counter) = (Vec::new(), Vec::new());
        for rule in &self.remap {
            let mut check = NodeTopics::default();
            let mut stack = StackTopics::default();
            let mut slots: Vec<&mut String> = stack.slots().into();
            slots.extend(check.slots());
            remap(std::slice::from_ref(rule), "stack", &names, slots)?;
            if stack == StackTopics::default() {
                counter.push(rule.clone());
            } else {
                own.push(rule.clone());
            }
        }
        let mut topics = StackTopics::default();
        remap(&own, "stack", &STACK_TOPIC_NAMES, topics.slots().into())?;
        let node = NodeRequest {
            domain_id: self.domain_id.clone(),
            use_sim_time: true,
            mission: (!words.trim().is_empty()).then_some(words),
            remap: counter,
            record: self.record.clone(),
            ..NodeRequest::default()
        }
        .validate()?;
        let mut options = MissionOptions::seeded(0);
        Strategy::Default.apply(&mut options);
        options.camera = self.camera.profile()?;
        Ok(StackJob {
            node,
            options,
            topics,
        })
    }
}

impl StackJob {
    /// The stack's own topics, after remapping.
    pub fn topics(&self) -> &StackTopics {
        &self.topics
    }

    /// Its counter.
    pub fn node(&self) -> &super::NodeJob {
        &self.node
    }

    /// The mission given on the command line, if any.
    pub fn mission(&self) -> Option<&crate::plan::MissionSpec> {
        self.node.mission.as_ref()
    }
}
