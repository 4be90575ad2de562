//! `fruitcount node`: the counter as a live ROS 2 node.

use super::{non_negative, parse_fruit};
use crate::error::{Error, Result};
use crate::node::{NodeTopics, TOPIC_NAMES};
use crate::plan::MissionSpec;
use crate::replay::ReplayOptions;
use fruitcount_ros::dds::{DdsOptions, parse_domain_id};
use std::time::Duration;

/// A node as asked for.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct NodeRequest {
    /// The DDS domain (default: `ROS_DOMAIN_ID`, else 0).
    pub domain_id: Option<String>,
    /// Topic remappings, ROS 2's `from:=to`.
    pub remap: Vec<String>,
    /// Time from `/clock` rather than the wall clock (ROS 2's `use_sim_time`).
    pub use_sim_time: bool,
    /// Count colour alone (no depth camera).
    pub no_depth: bool,
    /// The mission (default: the first valid one on `/red/plants_beds`).
    pub mission: Option<String>,
    /// Count only this fruit (default: the mission's species).
    pub fruit: Option<String>,
    /// The detector's parameters.
    pub params: crate::count::ParamsSource,
    /// Largest stamp difference of a colour/depth pair, seconds (default 0.02).
    pub pair_tolerance_s: Option<f64>,
    /// Stop after this long (seconds of wall time; default: run until stopped).
    pub duration_s: Option<f64>,
    /// Stop once the count has been published.
    pub exit_after_count: bool,
    /// Record what the node takes and publishes into this ROS 2 bag (MCAP).
    pub record: Option<std::path::PathBuf>,
}

/// A validated node, ready to join the domain.
#[derive(Debug)]
pub struct NodeJob {
    pub(crate) dds: DdsOptions,
    pub(crate) topics: NodeTopics,
    pub(crate) use_sim_time: bool,
    pub(crate) mission: Option<MissionSpec>,
    pub(crate) options: ReplayOptions,
    pub(crate) duration: Option<Duration>,
    pub(crate) exit_after_count: bool,
    pub(crate) record: Option<std::path::PathBuf>,
}

impl NodeRequest {
    /// Applies every rule.
    ///
    /// ```
    /// use fruitcount::request::NodeRequest;
    /// let bad = NodeRequest { remap: vec!["/red/odometry=/odom".into()], ..Default::default() };
    /// assert!(bad.validate().unwrap_err().to_string().contains("from:=to"));
    /// let ok = NodeRequest { remap: vec!["/red/odometry:=/uav/odom".into()], ..Default::default() };
    /// assert_eq!(ok.validate().unwrap().topics().odometry, "/uav/odom");
    /// ```
    ///
    /// # Errors
    /// [`Error::Usage`]: a domain id outside 0..=232 (or an invalid `ROS_DOMAIN_ID`), a remap
    /// that is not `from:=to` or names a topic the node does not have, a mission that does not
    /// parse, an unknown fruit, a negative tolerance or duration; a parameter file that does
    /// not load; a recording whose folder does not exist.
    pub fn validate(&self) -> Result<NodeJob> {
        let dds = dds_options(self.domain_id.as_deref())?;
        let mut topics = NodeTopics::default();
        remap(&self.remap, "node", &TOPIC_NAMES, topics.slots().into())?;
        let mission = self
            .mission
            .as_deref()
            .map(|m| MissionSpec::parse(m).map_err(|e| Error::Usage(format!("mission `{m}`: {e}"))))
            .transpose()?;
        let fruit = parse_fruit(self.fruit.as_deref())?;
        let defaults = ReplayOptions::default();
        let pair_tolerance_s = non_negative(
            "the pair tolerance",
            self.pair_tolerance_s.unwrap_or(defaults.pair_tolerance_s),
        )?;
        let duration = self
            .duration_s
            .map(|d| non_negative("the duration", d).map(Duration::from_secs_f64))
            .transpose()?;
        let detector = self.params.detector()?;
        if let Some(path) = &self.record {
            crate::io::check_parent_dir(path)?;
        }
        Ok(NodeJob {
            options: ReplayOptions {
                rgb_topic: Some(topics.colour.clone()),
                depth_topic: (!self.no_depth).then(|| topics.depth.clone()),
                colour_only: self.no_depth,
                odom_topic: Some(topics.odometry.clone()),
                fruit,
                detector,
                pair_tolerance_s,
                ..defaults
            },
            dds,
            topics,
            use_sim_time: self.use_sim_time,
            mission,
            duration,
            exit_after_count: self.exit_after_count,
            record: self.record.clone(),
        })
    }
}

/// How to join the ROS 2 system: the environment's options (`ROS_DOMAIN_ID`, the discovery
/// range), with `domain_id` over the environment's.
///
/// # Errors
/// [`Error::Usage`] for a domain id outside 0..=232 or an environment ROS 2 would refuse.
pub(crate) fn dds_options(domain_id: Option<&str>) -> Result<DdsOptions> {
    let mut dds = DdsOptions::from_env().map_err(|e| Error::Usage(e.to_string()))?;
    if let Some(d) = domain_id {
        dds.domain_id =
            parse_domain_id(d).map_err(|e| Error::Usage(format!("domain id `{d}`: {e}")))?;
    }
    Ok(dds)
}

/// Applies ROS 2 remapping rules (`from:=to`) to the topics of `who` (`slots`, named by
/// `names` before remapping).
///
/// # Errors
/// [`Error::Usage`] for a rule that is not `from:=to`, a target that is not a topic name, a
/// source the node does not have.
pub(crate) fn remap(
    rules: &[String],
    who: &str,
    names: &[&str],
    mut slots: Vec<&mut String>,
) -> Result<()> {
    for r in rules {
        let Some((from, to)) = r.split_once(":=") else {
            return Err(Error::Usage(format!(
                "remap `{r}`: expected from:=to, e.g. /red/odometry:=/uav/odom"
            )));
        };
        let (from, to) = (absolute(from), absolute(to));
        if to.len() < 2 || to.contains(char::is_whitespace) {
            return Err(Error::Usage(format!(
                "remap `{r}`: `{to}` is not a topic name"
            )));
        }
        let Some(k) = names.iter().position(|n| *n == from) else {
            return Err(Error::Usage(format!(
                "remap `{r}`: the {who} has no topic `{from}`; its topics are {}",
                names.join(", ")
            )));
        };
        *slots[k] = to;
    }
    Ok(())
}

/// `name` → `/name`.
fn absolute(name: &str) -> String {
    let name = name.trim();
    if name.starts_with('/') {
        name.to_string()
    } else {
        format!("/{name}")
    }
}

impl NodeJob {
    /// The topics, after remapping.
    pub fn topics(&self) -> &NodeTopics {
        &self.topics
    }

    /// The domain and discovery range.
    pub fn dds(&self) -> &DdsOptions {
        &self.dds
    }
}
