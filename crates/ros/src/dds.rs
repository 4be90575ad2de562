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
//! 5. **Middleware.** `RMW_IMPLEMENTATION=rmw_zenoh_cpp` puts the same participants, writers
//!    and readers on Zenoh instead, as rmw_zenoh speaks it ([`crate::rmw_zenoh`]); the DDS
//!    middlewares' names (`rmw_cyclonedds_cpp`, `rmw_fastrtps_cpp`, …) and no value keep DDS.
//!
//! [RustDDS]: https://github.com/Atostek/RustDDS

use crate::cdr::CdrError;
use crate::msg::RosMessage;
use crate::rmw_zenoh;
use rustdds::no_key::{DataReader, DataWriter, Decode, DefaultDecoder};
use rustdds::no_key::{DeserializerAdapter, SerializerAdapter};
use rustdds::policy::{Durability, History, Reliability};
use rustdds::{
    DomainParticipant, DomainParticipantBuilder, Publisher, QosPolicies, QosPolicyBuilder,
    RepresentationIdentifier, Subscriber, Timestamp, TopicKind,
};
use std::marker::PhantomData;
use std::net::{IpAddr, Ipv4Addr};

pub use crate::options::{
    DdsError, DdsOptions, DiscoveryRange, MAX_DOMAIN_ID, Middleware, Qos, ZenohOptions, dds_topic,
    dds_type, parse_domain_id, parse_middleware,
};
pub use rustdds::mio1;

type Result<T> = std::result::Result<T, DdsError>;

/// A profile as RustDDS's policies.
fn policies(qos: Qos) -> QosPolicies {
    let reliable = Reliability::Reliable {
        max_blocking_time: rustdds::Duration::from_millis(100),
    };
    let reliability = if qos.is_reliable() {
        reliable
    } else {
        Reliability::BestEffort
    };
    let durability = if qos == Qos::Latched {
        Durability::TransientLocal
    } else {
        Durability::Volatile
    };
    QosPolicyBuilder::new()
        .reliability(reliability)
        .durability(durability)
        .history(History::KeepLast {
            depth: qos.depth() as i32,
        })
        .build()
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

/// One participant: the process's presence in a ROS 2 domain, over DDS or Zenoh.
pub struct Participant {
    transport: Transport,
    options: DdsOptions,
}

enum Transport {
    Dds {
        participant: DomainParticipant,
        publisher: Publisher,
        subscriber: Subscriber,
    },
    Zenoh(rmw_zenoh::Session),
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
        if options.middleware == Middleware::Zenoh {
            return Ok(Self {
                transport: Transport::Zenoh(rmw_zenoh::Session::new(options)?),
                options: options.clone(),
            });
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
            transport: Transport::Dds {
                participant,
                publisher,
                subscriber,
            },
            options: options.clone(),
        })
    }

    /// The options it was made with.
    pub fn options(&self) -> &DdsOptions {
        &self.options
    }

    /// What a user should be told on joining: over Zenoh, that no router was reached (with
    /// rmw_zenoh's default configuration nobody is found without one).
    pub fn warning(&self) -> Option<&str> {
        match &self.transport {
            Transport::Dds { .. } => None,
            Transport::Zenoh(z) => z.warning(),
        }
    }

    /// How many subscriptions to `ros_topic` discovery has found in other participants
    /// (whatever their QoS).
    pub fn subscriptions(&self, ros_topic: &str) -> usize {
        let participant = match &self.transport {
            Transport::Dds { participant, .. } => participant,
            Transport::Zenoh(z) => return z.count("MS", ros_topic),
        };
        let name = dds_topic(ros_topic);
        participant
            .discovered_readers()
            .iter()
            .filter(|r| r.subscription_topic_data.topic_name() == &name)
            .count()
    }

    /// How many publishers of `ros_topic` discovery has found in other participants.
    pub fn publishers(&self, ros_topic: &str) -> usize {
        let participant = match &self.transport {
            Transport::Dds { participant, .. } => participant,
            Transport::Zenoh(z) => return z.count("MP", ros_topic),
        };
        let name = dds_topic(ros_topic);
        participant
            .discovered_writers()
            .iter()
            .filter(|w| w.publication_topic_data.topic_name == name)
            .count()
    }

    fn topic<M: RosMessage>(
        participant: &DomainParticipant,
        ros_topic: &str,
        qos: Qos,
    ) -> Result<rustdds::Topic> {
        participant
            .create_topic(
                dds_topic(ros_topic),
                dds_type(M::NAME),
                &policies(qos),
                TopicKind::NoKey,
            )
            .map_err(|e| create_error(format!("topic {ros_topic} ({})", M::NAME), e))
    }

    /// A publisher of `M` on the ROS 2 topic `ros_topic`.
    ///
    /// # Errors
    /// The library refused the topic or the writer.
    pub fn writer<M: RosMessage>(&self, ros_topic: &str, qos: Qos) -> Result<Writer<M>> {
        let inner = match &self.transport {
            Transport::Dds {
                participant,
                publisher,
                ..
            } => {
                let topic = Self::topic::<M>(participant, ros_topic, qos)?;
                WriterInner::Dds(
                    publisher
                        .create_datawriter_no_key::<M, CdrAdapter<M>>(&topic, Some(policies(qos)))
                        .map_err(|e| create_error(format!("a publisher on {ros_topic}"), e))?,
                )
            }
            Transport::Zenoh(z) => WriterInner::Zenoh(z.writer::<M>(ros_topic, qos)?),
        };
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
        let inner = match &self.transport {
            Transport::Dds {
                participant,
                subscriber,
                ..
            } => {
                let topic = Self::topic::<M>(participant, ros_topic, qos)?;
                ReaderInner::Dds(Box::new(
                    subscriber
                        .create_datareader_no_key::<Sample<M>, CdrAdapter<M>>(
                            &topic,
                            Some(policies(qos)),
                        )
                        .map_err(|e| create_error(format!("a subscription to {ros_topic}"), e))?,
                ))
            }
            Transport::Zenoh(z) => ReaderInner::Zenoh(z.reader::<M>(ros_topic, qos)?),
        };
        Ok(Reader {
            inner,
            topic: ros_topic.to_string(),
        })
    }
}

/// Publishes `M` on one topic.
pub struct Writer<M: RosMessage> {
    inner: WriterInner<M>,
    topic: String,
}

enum WriterInner<M: RosMessage> {
    Dds(DataWriter<M, CdrAdapter<M>>),
    Zenoh(rmw_zenoh::Writer<M>),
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
        let failed = |message| DdsError::Write {
            topic: self.topic.clone(),
            message,
        };
        match &self.inner {
            WriterInner::Dds(w) => w.write(message, Some(Timestamp::now())).map_err(|e| {
                failed(match e {
                    rustdds::dds::result::WriteError::Serialization { reason, .. } => reason,
                    other => other.to_string(),
                })
            }),
            WriterInner::Zenoh(w) => w.write(&message).map_err(failed),
        }
    }
}

/// Receives `M` from one topic.
pub struct Reader<M: RosMessage + 'static> {
    inner: ReaderInner<M>,
    topic: String,
}

enum ReaderInner<M: RosMessage + 'static> {
    Dds(Box<DataReader<Sample<M>, CdrAdapter<M>>>),
    Zenoh(rmw_zenoh::Reader<M>),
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
        let reader = match &mut self.inner {
            ReaderInner::Dds(r) => r,
            ReaderInner::Zenoh(r) => return r.take(&self.topic, TAKE_AT_MOST),
        };
        let mut out = Vec::new();
        while out.len() < TAKE_AT_MOST {
            match reader.take_next_sample() {
                Ok(Some(s)) => out.push(s.into_value().map_err(|e| {
                    format!("{}: a {} that does not decode: {e}", self.topic, M::NAME)
                })),
                Ok(None) => break,
                Err(e) => out.push(Err(format!("{}: {e}", self.topic))),
            }
        }
        out
    }

    /// Registers the reader with a `mio` poll, to wake when samples arrive. Over Zenoh the
    /// readers of one participant share one wake-up, with the first registered token (mio
    /// allows one `Waker` per poll): take from every reader when the poll wakes.
    ///
    /// # Errors
    /// The poll refused the registration.
    pub fn register(&mut self, registry: &mio1::Registry, token: mio1::Token) -> Result<()> {
        match &mut self.inner {
            ReaderInner::Dds(r) => registry.register(&mut **r, token, mio1::Interest::READABLE),
            ReaderInner::Zenoh(r) => r.register(registry, token),
        }
        .map_err(|e| create_error(format!("a wake-up for {}", self.topic), e))
    }
}
