//! What both middlewares share: how to join a ROS 2 system ([`DdsOptions`], read from the
//! environment as ROS 2 reads it), ROS 2's names on the wire, the QoS profiles, and the errors
//! of a live connection. [`crate::dds`] re-exports all of it.

/// What can go wrong on a live connection.
#[derive(Debug, thiserror::Error)]
pub enum DdsError {
    /// The environment or the options ask for what cannot be done.
    #[error("{0}")]
    Config(String),
    /// The DDS library refused to create an entity (a participant, topic, reader or writer).
    #[error("{what}: {message}")]
    Create {
        /// What was being created.
        what: String,
        /// The library's message.
        message: String,
    },
    /// A sample could not be sent.
    #[error("publishing on {topic}: {message}")]
    Write {
        /// The ROS 2 topic.
        topic: String,
        /// The library's message.
        message: String,
    },
}

type Result<T> = std::result::Result<T, DdsError>;

/// The largest DDS domain id (the RTPS port mapping's limit).
pub const MAX_DOMAIN_ID: u16 = 232;

/// Which peers discovery reaches.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiscoveryRange {
    /// This machine only (loopback).
    Localhost,
    /// The local networks (multicast), the DDS default.
    Subnet,
}

/// Which ROS 2 middleware (`rmw`) carries the samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Middleware {
    /// DDS-RTPS (RustDDS), which every DDS `rmw` speaks: Cyclone DDS, Fast DDS, Connext.
    #[default]
    Dds,
    /// Zenoh, as `rmw_zenoh_cpp` speaks it (Jazzy and later).
    Zenoh,
}

/// Zenoh's configuration, from the variables rmw_zenoh reads.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ZenohOptions {
    /// A Zenoh configuration file (`ZENOH_SESSION_CONFIG_URI`) instead of rmw_zenoh's
    /// defaults (a peer connecting to the router on `tcp/localhost:7447`).
    pub session_config: Option<String>,
    /// `key=value;key=value` changes to the configuration (`ZENOH_CONFIG_OVERRIDE`), each value
    /// JSON5: `connect/endpoints=["tcp/127.0.0.1:7448"]`.
    pub overrides: Option<String>,
}

/// How to join a ROS 2 system.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DdsOptions {
    /// The DDS domain (`ROS_DOMAIN_ID`), 0..=232.
    pub domain_id: u16,
    /// Which peers discovery reaches.
    pub range: DiscoveryRange,
    /// Which middleware carries the samples (`RMW_IMPLEMENTATION`).
    pub middleware: Middleware,
    /// Zenoh's configuration, when the middleware is Zenoh.
    pub zenoh: ZenohOptions,
}

impl Default for DdsOptions {
    fn default() -> Self {
        Self {
            domain_id: 0,
            range: DiscoveryRange::Subnet,
            middleware: Middleware::Dds,
            zenoh: ZenohOptions::default(),
        }
    }
}

impl std::fmt::Display for DdsOptions {
    /// `domain 42 (this machine only)`, or `domain 42 over Zenoh`, for log lines.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "domain {}", self.domain_id)?;
        match self.middleware {
            Middleware::Zenoh => return write!(f, " over Zenoh"),
            Middleware::Dds => {}
        }
        match self.range {
            DiscoveryRange::Localhost => write!(f, " (this machine only)"),
            DiscoveryRange::Subnet => Ok(()),
        }
    }
}

impl DdsOptions {
    /// The options ROS 2 takes from the environment: `ROS_DOMAIN_ID` (default 0),
    /// `ROS_AUTOMATIC_DISCOVERY_RANGE` (`LOCALHOST`, `SUBNET`, `SYSTEM_DEFAULT`; Iron and
    /// later) and, when that is unset, Humble's `ROS_LOCALHOST_ONLY=1`;
    /// `RMW_IMPLEMENTATION` (`rmw_zenoh_cpp` for Zenoh, a DDS middleware's name or nothing for
    /// DDS) and, for Zenoh, `ZENOH_SESSION_CONFIG_URI` and `ZENOH_CONFIG_OVERRIDE`.
    ///
    /// # Errors
    /// A domain id that is not a number in 0..=232; a discovery range this library cannot
    /// give (`OFF`, which allows no other process) or does not know; a middleware it does not
    /// speak.
    pub fn from_env() -> Result<Self> {
        Self::from_vars(|k| std::env::var(k).ok())
    }

    /// As [`DdsOptions::from_env`], reading variables through `var`.
    ///
    /// ```
    /// use fruitcount_ros::dds::{DdsOptions, DiscoveryRange};
    /// let env = |k: &str| match k {
    ///     "ROS_DOMAIN_ID" => Some("7".to_string()),
    ///     "ROS_LOCALHOST_ONLY" => Some("1".to_string()),
    ///     _ => None,
    /// };
    /// let o = DdsOptions::from_vars(env).unwrap();
    /// assert_eq!((o.domain_id, o.range), (7, DiscoveryRange::Localhost));
    /// assert!(DdsOptions::from_vars(|k| (k == "ROS_DOMAIN_ID").then(|| "300".into())).is_err());
    /// ```
    ///
    /// # Errors
    /// As [`DdsOptions::from_env`].
    pub fn from_vars(var: impl Fn(&str) -> Option<String>) -> Result<Self> {
        let domain_id = match var("ROS_DOMAIN_ID").filter(|v| !v.trim().is_empty()) {
            None => 0,
            Some(v) => parse_domain_id(&v)
                .map_err(|e| DdsError::Config(format!("ROS_DOMAIN_ID={v}: {e}")))?,
        };
        let range = match var("ROS_AUTOMATIC_DISCOVERY_RANGE")
            .map(|v| v.trim().to_ascii_uppercase())
            .filter(|v| !v.is_empty())
        {
            Some(v) if v == "LOCALHOST" => DiscoveryRange::Localhost,
            Some(v) if v == "SUBNET" || v == "SYSTEM_DEFAULT" => DiscoveryRange::Subnet,
            Some(v) if v == "OFF" => {
                return Err(DdsError::Config(
                    "ROS_AUTOMATIC_DISCOVERY_RANGE=OFF allows no other process; use LOCALHOST to stay on this machine".into(),
                ));
            }
            Some(v) => {
                return Err(DdsError::Config(format!(
                    "ROS_AUTOMATIC_DISCOVERY_RANGE={v}: expected LOCALHOST, SUBNET or SYSTEM_DEFAULT"
                )));
            }
            None if var("ROS_LOCALHOST_ONLY").is_some_and(|v| v.trim() == "1") => {
                DiscoveryRange::Localhost
            }
            None => DiscoveryRange::Subnet,
        };
        let middleware = match var("RMW_IMPLEMENTATION") {
            Some(v) => parse_middleware(&v)
                .map_err(|e| DdsError::Config(format!("RMW_IMPLEMENTATION={}: {e}", v.trim())))?,
            None => Middleware::Dds,
        };
        let set = |k: &str| var(k).filter(|v| !v.trim().is_empty());
        Ok(Self {
            domain_id,
            range,
            middleware,
            zenoh: ZenohOptions {
                session_config: set("ZENOH_SESSION_CONFIG_URI"),
                overrides: set("ZENOH_CONFIG_OVERRIDE"),
            },
        })
    }
}

/// A middleware by its `rmw` name (`rmw_zenoh_cpp`, `rmw_cyclonedds_cpp`, …) or by `zenoh`
/// and `dds`; an empty name is DDS, ROS 2's default.
///
/// ```
/// use fruitcount_ros::dds::{Middleware, parse_middleware};
/// assert_eq!(parse_middleware("rmw_zenoh_cpp"), Ok(Middleware::Zenoh));
/// assert_eq!(parse_middleware("rmw_cyclonedds_cpp"), Ok(Middleware::Dds));
/// assert!(parse_middleware("rmw_iceoryx_cpp").is_err());
/// ```
///
/// # Errors
/// A name of neither.
pub fn parse_middleware(name: &str) -> std::result::Result<Middleware, String> {
    match name.trim() {
        "" | "dds" | "rmw_cyclonedds_cpp" | "rmw_fastrtps_cpp" | "rmw_fastrtps_dynamic_cpp"
        | "rmw_connextdds" => Ok(Middleware::Dds),
        "zenoh" | "rmw_zenoh_cpp" => Ok(Middleware::Zenoh),
        _ => Err(
            "expected rmw_zenoh_cpp (Zenoh), or a DDS middleware: rmw_cyclonedds_cpp, rmw_fastrtps_cpp, rmw_fastrtps_dynamic_cpp, rmw_connextdds"
                .into(),
        ),
    }
}

/// A domain id, 0..=232.
///
/// # Errors
/// Not a number, or above 232.
pub fn parse_domain_id(s: &str) -> std::result::Result<u16, String> {
    match s.trim().parse::<u16>() {
        Ok(d) if d <= MAX_DOMAIN_ID => Ok(d),
        _ => Err(format!(
            "a domain id is a whole number from 0 to {MAX_DOMAIN_ID}"
        )),
    }
}

/// The DDS topic of a ROS 2 topic: `/red/odometry` → `rt/red/odometry`.
///
/// ```
/// assert_eq!(fruitcount_ros::dds::dds_topic("/red/odometry"), "rt/red/odometry");
/// assert_eq!(fruitcount_ros::dds::dds_topic("fruit_count"), "rt/fruit_count");
/// ```
pub fn dds_topic(ros_topic: &str) -> String {
    format!("rt/{}", ros_topic.trim_start_matches('/'))
}

/// The DDS type of a ROS 2 message type: `sensor_msgs/msg/Image` →
/// `sensor_msgs::msg::dds_::Image_`.
///
/// ```
/// assert_eq!(
///     fruitcount_ros::dds::dds_type("sensor_msgs/msg/Image"),
///     "sensor_msgs::msg::dds_::Image_"
/// );
/// ```
pub fn dds_type(ros_type: &str) -> String {
    match ros_type.rsplit_once('/') {
        Some((package, name)) => format!("{}::dds_::{name}_", package.replace('/', "::")),
        None => format!("{ros_type}_"),
    }
}

/// The quality of service of a topic, as ROS 2's profiles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Qos {
    /// `rmw_qos_profile_sensor_data`: best effort, volatile, keep last 5. A best-effort
    /// reader also takes a reliable writer's samples.
    SensorData,
    /// Sensor data kept deeper: best effort, volatile, keep last 100, for a stream whose every
    /// sample the reader needs (odometry, to interpolate the pose at each frame's stamp); it
    /// matches the same peers as [`Qos::SensorData`]. Deep on both sides: RustDDS sends a
    /// writer's samples from its history on its own thread, so a burst written faster than
    /// that thread sends keeps only the history's last `depth` (measured: 50 samples written
    /// at once to a keep-last-5 writer, 5 arrive; a best-effort reader keeps its last `depth`
    /// until taken).
    SensorStream,
    /// `rmw_qos_profile_default`: reliable, volatile, keep last 10.
    Reliable,
    /// tf2_ros's `DynamicBroadcasterQoS` and `DynamicListenerQoS` for `/tf`: reliable,
    /// volatile, keep last 100. A transform buffer interpolates between samples, and a
    /// reliable writer keeps only its history's last `depth` of a burst too (as
    /// [`Qos::SensorStream`] says).
    Tf,
    /// Latched: reliable, transient local, keep last 1; a late subscriber gets the last
    /// sample.
    Latched,
}

impl Qos {
    /// Whether delivery is reliable (else best effort): all but the sensor profiles.
    pub fn is_reliable(self) -> bool {
        !matches!(self, Qos::SensorData | Qos::SensorStream)
    }

    /// The history's depth: keep last 5, 100, 10, 100 or 1.
    pub fn depth(self) -> usize {
        match self {
            Qos::SensorData => 5,
            Qos::SensorStream => 100,
            Qos::Reliable => 10,
            Qos::Tf => 100,
            Qos::Latched => 1,
        }
    }
}
