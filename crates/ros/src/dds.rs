//! Live ROS 2 without ROS: DDS-RTPS (the pure-Rust [RustDDS]) with ROS 2's conventions, and the
//! messages of [`crate::msg`] as the one definition of every type on the wire.
//!
//! # How it works
//!
//! 1. **Names.** A ROS 2 topic `/red/odometry` is the DDS topic `rt/red/odometry`, and the type
//!    `nav_msgs/msg/Odometry` is `nav_msgs::msg::dds_::Odometry_` ([`dds_topic`],
//!    [`dds_type`]), the mapping every ROS 2 middleware (`rmw`) of DDS uses.
//! 2. **Bytes.** Samples are encoded and decoded by the project's own CDR codec
//!    ([`RosMessage::encode`], [`RosMessage::decode_body`]) through an adapter, so a message
//!    published live is byte for byte the message a recording holds. A sample that does not
//!    decode is handed to the reader as an error of its own, not a broken reader.
//! 3. **Quality of service.** The three profiles ROS 2 uses for this kind of data ([`Qos`]):
//!    sensor data (best effort, keep last 5), the default (reliable, keep last 10) and latched
//!    (reliable, transient local, keep last 1).
//! 4. **Discovery.** `ROS_DOMAIN_ID`, `ROS_AUTOMATIC_DISCOVERY_RANGE` (Iron and later) and
//!    Humble's `ROS_LOCALHOST_ONLY` are read as ROS 2 reads them ([`DdsOptions::from_env`]).
//!    Localhost-only discovery advertises only `127.0.0.1` and finds peers by unicast on the
//!    well-known ports, as loopback has no multicast.
//!
//! [RustDDS]: https://github.com/Atostek/RustDDS

use crate::cdr::CdrError;
use crate::msg::RosMessage;
use rustdds::no_key::{DataReader, DataWriter, Decode, DefaultDecoder};
use rustdds::no_key::{DeserializerAdapter, SerializerAdapter};
use rustdds::policy::{Durability, History, Reliability};
use rustdds::{
    DomainParticipant, DomainParticipantBuilder, Publisher, QosPolicies, QosPolicyBuilder,
    RepresentationIdentifier, Subscriber, Timestamp, TopicKind,
};
use std::marker::PhantomData;
use std::net::{IpAddr, Ipv4Addr};

pub use rustdds::mio1;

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

/// How to join a ROS 2 system.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DdsOptions {
    /// The DDS domain (`ROS_DOMAIN_ID`), 0..=232.
    pub domain_id: u16,
    /// Which peers discovery reaches.
    pub range: DiscoveryRange,
}

impl Default for DdsOptions {
    fn default() -> Self {
        Self {
            domain_id: 0,
            range: DiscoveryRange::Subnet,
        }
    }
}

impl std::fmt::Display for DdsOptions {
    /// `domain 42 (this machine only)`, for log lines.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "domain {}", self.domain_id)?;
        match self.range {
            DiscoveryRange::Localhost => write!(f, " (this machine only)"),
            DiscoveryRange::Subnet => Ok(()),
        }
    }
}

impl DdsOptions {
    /// The options ROS 2 takes from the environment: `ROS_DOMAIN_ID` (default 0),
    /// `ROS_AUTOMATIC_DISCOVERY_RANGE` (`LOCALHOST`, `SUBNET`, `SYSTEM_DEFAULT`; Iron and
    /// later) and, when that is unset, Humble's `ROS_LOCALHOST_ONLY=1`.
    ///
    /// # Errors
    /// A domain id that is not a number in 0..=232; a discovery range this library cannot
    /// give (`OFF`, which allows no other process) or does not know.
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
        Ok(Self { domain_id, range })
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
    /// Sensor data kept deeper on the reader's side: best effort, volatile, keep last 100,
    /// for a stream whose every sample the reader needs (odometry, to interpolate the pose at
    /// each frame's stamp); it matches the same writers as [`Qos::SensorData`].
    SensorStream,
    /// `rmw_qos_profile_default`: reliable, volatile, keep last 10.
    Reliable,
    /// Latched: reliable, transient local, keep last 1; a late subscriber gets the last
    /// sample.
    Latched,
}

impl Qos {
    fn policies(self) -> QosPolicies {
        let reliable = Reliability::Reliable {
            max_blocking_time: rustdds::Duration::from_millis(100),
        };
        let (reliability, durability, depth) = match self {
            Qos::SensorData => (Reliability::BestEffort, Durability::Volatile, 5),
            Qos::SensorStream => (Reliability::BestEffort, Durability::Volatile, 100),
            Qos::Reliable => (reliable, Durability::Volatile, 10),
            Qos::Latched => (reliable, Durability::TransientLocal, 1),
        };
        QosPolicyBuilder::new()
            .reliability(reliability)
            .durability(durability)
            .history(History::KeepLast { depth })
            .build()
    }
}

/// The serializer and deserializer of the project's messages for RustDDS.
pub struct CdrAdapter<M>(PhantomData<M>);

/// What a reader hands out: the message, or why its bytes did not decode.
pub type Sample<M> = std::result::Result<M, CdrError>;

impl<M: RosMessage> SerializerAdapter<M> for CdrAdapter<M> {
    type Error = CdrError;
    fn output_encoding() -> RepresentationIdentifier {
        RepresentationIdentifier::CDR_LE
    }
    fn to_bytes(value: &M) -> std::result::Result<rustdds::bytes::Bytes, CdrError> {
        // DDS carries the encapsulation header apart from the body.
        Ok(rustdds::bytes::Bytes::from(value.encode()).slice(4..))
    }
}

const ENCODINGS: [RepresentationIdentifier; 4] = [
    RepresentationIdentifier::CDR_LE,
    RepresentationIdentifier::CDR_BE,
    RepresentationIdentifier::CDR2_LE,
    RepresentationIdentifier::CDR2_BE,
];

impl<M: RosMessage> DeserializerAdapter<Sample<M>> for CdrAdapter<M> {
    type Error = CdrError;
    type Decoded = Sample<M>;
    fn supported_encodings() -> &'static [RepresentationIdentifier] {
        &ENCODINGS
    }
    fn transform_decoded(decoded: Sample<M>) -> Sample<M> {
        decoded
    }
}

/// Decodes a sample's body with [`RosMessage::decode_body`]; never fails, so one bad sample
/// is one error in the stream.
pub struct CdrDecoder<M>(PhantomData<M>);

impl<M> Clone for CdrDecoder<M> {
    fn clone(&self) -> Self {
        CdrDecoder(PhantomData)
    }
}

impl<'de, M: RosMessage> Decode<'de, Sample<M>> for CdrDecoder<M> {
    type Error = CdrError;
    fn decode_bytes(
        self,
        input_bytes: &'de [u8],
        encoding: RepresentationIdentifier,
    ) -> std::result::Result<Sample<M>, CdrError> {
        let kind = u16::from_be_bytes(encoding.to_bytes());
        Ok(M::decode_body(kind, input_bytes))
    }
}

impl<M: RosMessage> DefaultDecoder<Sample<M>> for CdrAdapter<M> {
    type Decoder = CdrDecoder<M>;
    const DECODER: CdrDecoder<M> = CdrDecoder(PhantomData);
}

/// One DDS participant: the process's presence in a ROS 2 domain.
pub struct Participant {
    participant: DomainParticipant,
    publisher: Publisher,
    subscriber: Subscriber,
    options: DdsOptions,
}

impl std::fmt::Debug for Participant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Participant")
            .field("options", &self.options)
            .finish_non_exhaustive()
    }
}

fn create_error(what: impl Into<String>, e: impl std::fmt::Display) -> DdsError {
    DdsError::Create {
        what: what.into(),
        message: e.to_string(),
    }
}

impl Participant {
    /// Joins the domain.
    ///
    /// # Errors
    /// A domain id above 232; the library could not open its sockets.
    pub fn new(options: &DdsOptions) -> Result<Self> {
        if options.domain_id > MAX_DOMAIN_ID {
            return Err(DdsError::Config(format!(
                "domain id {}: a domain id is a whole number from 0 to {MAX_DOMAIN_ID}",
                options.domain_id
            )));
        }
        let mut builder = DomainParticipantBuilder::new(options.domain_id);
        if options.range == DiscoveryRange::Localhost {
            builder = builder.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]);
        }
        let what = || format!("a DDS participant in domain {}", options.domain_id);
        let participant = builder.build().map_err(|e| create_error(what(), e))?;
        let qos = QosPolicyBuilder::new().build();
        let publisher = participant
            .create_publisher(&qos)
            .map_err(|e| create_error(what(), e))?;
        let subscriber = participant
            .create_subscriber(&qos)
            .map_err(|e| create_error(what(), e))?;
        Ok(Self {
            participant,
            publisher,
            subscriber,
            options: options.clone(),
        })
    }

    /// The options it was made with.
    pub fn options(&self) -> &DdsOptions {
        &self.options
    }

    /// How many subscriptions to `ros_topic` discovery has found in other participants
    /// (whatever their QoS).
    pub fn subscriptions(&self, ros_topic: &str) -> usize {
        let name = dds_topic(ros_topic);
        self.participant
            .discovered_readers()
            .iter()
            .filter(|r| r.subscription_topic_data.topic_name() == &name)
            .count()
    }

    /// How many publishers of `ros_topic` discovery has found in other participants.
    pub fn publishers(&self, ros_topic: &str) -> usize {
        let name = dds_topic(ros_topic);
        self.participant
            .discovered_writers()
            .iter()
            .filter(|w| w.publication_topic_data.topic_name == name)
            .count()
    }

    fn topic<M: RosMessage>(&self, ros_topic: &str, qos: Qos) -> Result<rustdds::Topic> {
        self.participant
            .create_topic(
                dds_topic(ros_topic),
                dds_type(M::NAME),
                &qos.policies(),
                TopicKind::NoKey,
            )
            .map_err(|e| create_error(format!("topic {ros_topic} ({})", M::NAME), e))
    }

    /// A publisher of `M` on the ROS 2 topic `ros_topic`.
    ///
    /// # Errors
    /// The library refused the topic or the writer.
    pub fn writer<M: RosMessage>(&self, ros_topic: &str, qos: Qos) -> Result<Writer<M>> {
        let topic = self.topic::<M>(ros_topic, qos)?;
        let inner = self
            .publisher
            .create_datawriter_no_key::<M, CdrAdapter<M>>(&topic, Some(qos.policies()))
            .map_err(|e| create_error(format!("a publisher on {ros_topic}"), e))?;
        Ok(Writer {
            inner,
            topic: ros_topic.to_string(),
        })
    }

    /// A subscription to `M` on the ROS 2 topic `ros_topic`.
    ///
    /// # Errors
    /// The library refused the topic or the reader.
    pub fn reader<M: RosMessage + 'static>(&self, ros_topic: &str, qos: Qos) -> Result<Reader<M>> {
        let topic = self.topic::<M>(ros_topic, qos)?;
        let inner = self
            .subscriber
            .create_datareader_no_key::<Sample<M>, CdrAdapter<M>>(&topic, Some(qos.policies()))
            .map_err(|e| create_error(format!("a subscription to {ros_topic}"), e))?;
        Ok(Reader {
            inner,
            topic: ros_topic.to_string(),
        })
    }
}

/// Publishes `M` on one topic.
pub struct Writer<M: RosMessage> {
    inner: DataWriter<M, CdrAdapter<M>>,
    topic: String,
}

impl<M: RosMessage> Writer<M> {
    /// The ROS 2 topic.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// Publishes one message.
    ///
    /// # Errors
    /// The library could not send it (its threads are gone, or a reliable reader blocked it
    /// for longer than 100 ms).
    pub fn write(&self, message: M) -> Result<()> {
        self.inner
            .write(message, Some(Timestamp::now()))
            .map_err(|e| DdsError::Write {
                topic: self.topic.clone(),
                message: match e {
                    rustdds::dds::result::WriteError::Serialization { reason, .. } => reason,
                    other => other.to_string(),
                },
            })
    }
}

/// Receives `M` from one topic.
pub struct Reader<M: RosMessage + 'static> {
    inner: DataReader<Sample<M>, CdrAdapter<M>>,
    topic: String,
}

/// At most this many samples are taken from one reader per call of [`Reader::take`].
const TAKE_AT_MOST: usize = 256;

impl<M: RosMessage + 'static> Reader<M> {
    /// The ROS 2 topic.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// Every sample that has arrived (at most 256), oldest first: messages, or errors for the
    /// samples that did not decode (named by topic).
    pub fn take(&mut self) -> Vec<std::result::Result<M, String>> {
        let mut out = Vec::new();
        while out.len() < TAKE_AT_MOST {
            match self.inner.take_next_sample() {
                Ok(Some(s)) => out.push(s.into_value().map_err(|e| {
                    format!("{}: a {} that does not decode: {e}", self.topic, M::NAME)
                })),
                Ok(None) => break,
                Err(e) => out.push(Err(format!("{}: {e}", self.topic))),
            }
        }
        out
    }

    /// Registers the reader with a `mio` poll, to wake when samples arrive.
    ///
    /// # Errors
    /// The poll refused the registration.
    pub fn register(&mut self, registry: &mio1::Registry, token: mio1::Token) -> Result<()> {
        registry
            .register(&mut self.inner, token, mio1::Interest::READABLE)
            .map_err(|e| create_error(format!("a wake-up for {}", self.topic), e))
    }
}
