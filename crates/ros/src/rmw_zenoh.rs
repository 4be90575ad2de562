//! Live ROS 2 over Zenoh, as `rmw_zenoh_cpp` (Jazzy and later) speaks it: the second
//! transport behind [`crate::dds::Participant`], chosen with `RMW_IMPLEMENTATION=rmw_zenoh_cpp`.
//!
//! # How it works
//!
//! 1. **Session.** One Zenoh session per participant, configured as rmw_zenoh configures
//!    its nodes: a peer that finds the others through the Zenoh router on
//!    `tcp/localhost:7447` (`ros2 run rmw_zenoh_cpp rmw_zenohd`), multicast scouting off.
//!    `ZENOH_SESSION_CONFIG_URI` replaces that configuration with a file, and
//!    `ZENOH_CONFIG_OVERRIDE` (`key=value;key=value`) changes keys of it.
//! 2. **Keys.** A topic `/red/odometry` of `nav_msgs/msg/Odometry` in domain 0 is the key
//!    `0/red/odometry/nav_msgs::msg::dds_::Odometry_/RIHS01_…`: the domain, the topic, the DDS
//!    type name and the type hash ([`crate::type_hash`]), so only the same type matches.
//! 3. **Samples.** The payload is the CDR message with its encapsulation header, as a
//!    recording holds it. Each carries rmw_zenoh's attachment: the sequence number, the source
//!    time in nanoseconds and the 16-byte id of the publisher, in Zenoh's serialization.
//! 4. **Quality of service.** Best-effort and reliable are Zenoh's reliability marks;
//!    transient local (latched) is an advanced publisher with a cache of the history's depth
//!    and an advanced subscriber that queries the caches of the publishers it finds, late
//!    ones too, as rmw_zenoh does.
//! 5. **Graph.** A liveliness token per node, publisher and subscription, under
//!    `@ros2_lv/<domain>/…` in rmw_zenoh's layout (so `ros2 node list` and `ros2 topic info`
//!    see them), and a liveliness subscriber that counts the other processes' endpoints.

use crate::msg::RosMessage;
use crate::options::{DdsError, DdsOptions, Qos, dds_type};
use crate::type_hash::rihs01;
use rustdds::mio1;
use sha2::{Digest, Sha256};
use std::collections::{HashMap, VecDeque};
use std::marker::PhantomData;
use std::sync::atomic::{AtomicI64, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;
use zenoh::Wait;
use zenoh::qos::{CongestionControl, Reliability};
use zenoh::sample::{Sample, SampleKind};
use zenoh_ext::{
    AdvancedPublisher, AdvancedPublisherBuilderExt, AdvancedSubscriber,
    AdvancedSubscriberBuilderExt, CacheConfig, HistoryConfig, MissDetectionConfig, RecoveryConfig,
};

type Result<T> = std::result::Result<T, DdsError>;

/// The router rmw_zenoh's nodes connect to unless configured otherwise.
pub const DEFAULT_ROUTER: &str = "tcp/localhost:7447";

fn create_error(what: impl Into<String>, e: impl std::fmt::Display) -> DdsError {
    DdsError::Create {
        what: what.into(),
        message: message(e),
    }
}

/// Zenoh's error text for a user: without the source location it ends with, and unquoted.
///
/// `Str("unknown key") at /…/zenoh-1.10.2/src/api/config.rs:86.` → `unknown key`.
fn message(e: impl std::fmt::Display) -> String {
    let s = e.to_string();
    let s = match s.rfind(" at ") {
        Some(i) if s[i..].contains(".rs:") => s[..i].to_string(),
        _ => s,
    };
    match s.strip_prefix("Str(\"").and_then(|r| r.strip_suffix("\")")) {
        Some(inner) => inner.to_string(),
        None => s,
    }
}

/// The session's configuration: rmw_zenoh's defaults or the file of
/// `ZENOH_SESSION_CONFIG_URI`, then the `key=value` pairs of `ZENOH_CONFIG_OVERRIDE`.
fn config(o: &DdsOptions) -> Result<zenoh::Config> {
    let mut c = match &o.zenoh.session_config {
        Some(path) => zenoh::Config::from_file(path).map_err(|e| {
            DdsError::Config(format!("ZENOH_SESSION_CONFIG_URI={path}: {}", message(e)))
        })?,
        None => {
            let mut c = zenoh::Config::default();
            let router = format!("[\"{DEFAULT_ROUTER}\"]");
            for (k, v) in [
                ("mode", "\"peer\""),
                ("connect/endpoints", router.as_str()),
                ("listen/endpoints", "[\"tcp/localhost:0\"]"),
                ("scouting/multicast/enabled", "false"),
            ] {
                c.insert_json5(k, v)
                    .map_err(|e| create_error(format!("the Zenoh configuration's {k}"), e))?;
            }
            c
        }
    };
    if let Some(overrides) = &o.zenoh.overrides {
        for pair in overrides.split(';').filter(|p| !p.trim().is_empty()) {
            let (k, v) = pair.split_once('=').ok_or_else(|| {
                DdsError::Config(format!(
                    "ZENOH_CONFIG_OVERRIDE: `{pair}` is not key=value (e.g. connect/endpoints=[\"tcp/127.0.0.1:7447\"])"
                ))
            })?;
            c.insert_json5(k.trim(), v.trim()).map_err(|e| {
                DdsError::Config(format!("ZENOH_CONFIG_OVERRIDE: `{pair}`: {}", message(e)))
            })?;
        }
    }
    Ok(c)
}

/// `/red/odometry` → `%red%odometry`: a name as one chunk of a liveliness key.
fn mangle(name: &str) -> String {
    if name.is_empty() {
        "%".into()
    } else {
        name.replace('/', "%")
    }
}

/// rmw_zenoh's QoS chunk: each policy that differs from ROS 2's default profile
/// (reliable, volatile, keep last 10), by its `rmw_qos_*_policy_e` value.
fn qos_chunk(qos: Qos) -> &'static str {
    match qos {
        Qos::SensorData => "2::,5:,:,:,,",
        Qos::SensorStream => "2::,100:,:,:,,",
        Qos::Reliable => "::,:,:,:,,",
        Qos::Tf => "::,100:,:,:,,",
        Qos::Latched => ":1:,1:,:,:,,",
    }
}

/// An endpoint another process declared: (kind `MP`/`MS`, mangled topic).
type Endpoint = (String, String);

/// One participant's Zenoh session.
pub(crate) struct Session {
    session: zenoh::Session,
    domain_id: u16,
    zid: String,
    node: String,
    next_id: AtomicU64,
    /// Why this session may find nobody: no router reached when it opened.
    warning: Option<String>,
    graph: Arc<Mutex<HashMap<String, Endpoint>>>,
    /// The one wake-up of the poll its readers are registered with (mio allows one per poll).
    waker: Arc<Mutex<Option<Arc<mio1::Waker>>>>,
    _graph_subscriber: zenoh::pubsub::Subscriber<()>,
    _node_token: zenoh::liveliness::LivelinessToken,
}

impl Session {
    /// Opens the session and declares the node.
    pub(crate) fn new(options: &DdsOptions) -> Result<Self> {
        let what = || format!("a Zenoh session in domain {}", options.domain_id);
        let config = config(options)?;
        let endpoints = config
            .get_json("connect/endpoints")
            .unwrap_or_else(|_| "[]".into());
        let session = zenoh::open(config)
            .wait()
            .map_err(|e| create_error(what(), e))?;
        // A peer that reaches its router is connected when `open` returns (about 3 ms on
        // loopback); one that does not has tried for 0.5 s and keeps trying.
        let warning = (session.info().routers_zid().wait().count() == 0).then(|| {
            format!(
                "no Zenoh router reached at {endpoints}: rmw_zenoh's nodes find each other through one \
                 (`ros2 run rmw_zenoh_cpp rmw_zenohd`, or another with ZENOH_CONFIG_OVERRIDE); \
                 still trying"
            )
        });
        let zid = session.zid().to_string();
        let domain_id = options.domain_id;
        // A node name of its own per session, as ROS 2 wants node names unique.
        let node = format!("fruitcount_{}", &zid[..zid.len().min(8)]);
        let graph: Arc<Mutex<HashMap<String, Endpoint>>> = Arc::default();
        let seen = Arc::clone(&graph);
        let own = format!("@ros2_lv/{domain_id}/{zid}/");
        let graph_subscriber = session
            .liveliness()
            .declare_subscriber(format!("@ros2_lv/{domain_id}/**"))
            .history(true)
            .callback(move |s: Sample| {
                let key = s.key_expr().as_str();
                if key.starts_with(&own) {
                    return;
                }
                let mut g = seen.lock().unwrap_or_else(PoisonError::into_inner);
                match s.kind() {
                    SampleKind::Delete => {
                        g.remove(key);
                    }
                    SampleKind::Put => {
                        let parts: Vec<&str> = key.split('/').collect();
                        if parts.len() > 9 {
                            g.insert(key.to_string(), (parts[5].into(), parts[9].into()));
                        }
                    }
                }
            })
            .wait()
            .map_err(|e| create_error(format!("{}'s graph", what()), e))?;
        let node_token = session
            .liveliness()
            .declare_token(format!("@ros2_lv/{domain_id}/{zid}/0/0/NN/%/%/{node}"))
            .wait()
            .map_err(|e| create_error(format!("{}'s node", what()), e))?;
        Ok(Self {
            session,
            domain_id,
            zid,
            node,
            next_id: AtomicU64::new(1),
            warning,
            graph,
            waker: Arc::default(),
            _graph_subscriber: graph_subscriber,
            _node_token: node_token,
        })
    }

    /// Why this session may find nobody (no router reached), for the log.
    pub(crate) fn warning(&self) -> Option<&str> {
        self.warning.as_deref()
    }

    /// How many endpoints of `kind` (`MP`, `MS`) on `ros_topic` other sessions declared.
    pub(crate) fn count(&self, kind: &str, ros_topic: &str) -> usize {
        let topic = mangle(&format!("/{}", ros_topic.trim_start_matches('/')));
        let g = self.graph.lock().unwrap_or_else(PoisonError::into_inner);
        g.values().filter(|(k, t)| k == kind && *t == topic).count()
    }

    /// The data key and the liveliness key of a new endpoint, and its 16-byte id.
    fn endpoint<M: RosMessage>(
        &self,
        kind: &str,
        ros_topic: &str,
        qos: Qos,
    ) -> Result<(String, String, [u8; 16])> {
        let topic = format!("/{}", ros_topic.trim_start_matches('/'));
        let ty = dds_type(M::NAME);
        let hash = rihs01::<M>().map_err(|e| create_error(format!("a key for {ros_topic}"), e))?;
        let key = format!(
            "{}/{}/{ty}/{hash}",
            self.domain_id,
            topic.trim_start_matches('/')
        );
        let id = self.next_id.fetch_add(1, Ordering::Relaxed);
        let token_key = format!(
            "@ros2_lv/{}/{}/0/{id}/{kind}/%/%/{}/{}/{ty}/{hash}/{}",
            self.domain_id,
            self.zid,
            self.node,
            mangle(&topic),
            qos_chunk(qos)
        );
        let digest = Sha256::digest(token_key.as_bytes());
        let mut gid = [0u8; 16];
        gid.copy_from_slice(&digest[..16]);
        Ok((key, token_key, gid))
    }

    /// Declares an endpoint's graph entry. It comes after the endpoint itself, as in
    /// rmw_zenoh: declarations travel in order, so a peer that sees the entry has the route.
    fn announce(
        &self,
        token_key: String,
        ros_topic: &str,
    ) -> Result<zenoh::liveliness::LivelinessToken> {
        self.session
            .liveliness()
            .declare_token(token_key)
            .wait()
            .map_err(|e| create_error(format!("the graph entry of {ros_topic}"), e))
    }

    pub(crate) fn writer<M: RosMessage>(&self, ros_topic: &str, qos: Qos) -> Result<Writer<M>> {
        let (key, token_key, gid) = self.endpoint::<M>("MP", ros_topic, qos)?;
        let what = || format!("a publisher on {ros_topic}");
        let reliability = if qos.is_reliable() {
            Reliability::Reliable
        } else {
            Reliability::BestEffort
        };
        let builder = self
            .session
            .declare_publisher(key)
            .congestion_control(CongestionControl::Drop)
            .reliability(reliability);
        let publisher = if qos == Qos::Latched {
            Publisher::Advanced(
                builder
                    .cache(CacheConfig::default().max_samples(qos.depth()))
                    .sample_miss_detection(
                        MissDetectionConfig::default()
                            .sporadic_heartbeat(Duration::from_millis(500)),
                    )
                    .publisher_detection()
                    .wait()
                    .map_err(|e| create_error(what(), e))?,
            )
        } else {
            Publisher::Plain(builder.wait().map_err(|e| create_error(what(), e))?)
        };
        Ok(Writer {
            publisher,
            sequence: AtomicI64::new(1),
            gid,
            _token: self.announce(token_key, ros_topic)?,
            _message: PhantomData,
        })
    }

    pub(crate) fn reader<M: RosMessage + 'static>(
        &self,
        ros_topic: &str,
        qos: Qos,
    ) -> Result<Reader<M>> {
        let (key, token_key, _) = self.endpoint::<M>("MS", ros_topic, qos)?;
        let what = || format!("a subscription to {ros_topic}");
        let inbox = Arc::new(Inbox {
            samples: Mutex::default(),
            depth: qos.depth(),
            waker: Mutex::default(),
        });
        let into = Arc::clone(&inbox);
        let builder = self
            .session
            .declare_subscriber(key)
            .callback(move |s: Sample| into.push(s.payload().to_bytes().into_owned()));
        let subscriber = if qos == Qos::Latched {
            Subscriber::Advanced {
                _held: builder
                    .history(
                        HistoryConfig::default()
                            .detect_late_publishers()
                            .max_samples(qos.depth()),
                    )
                    .recovery(RecoveryConfig::default().heartbeat())
                    .subscriber_detection()
                    .wait()
                    .map_err(|e| create_error(what(), e))?,
            }
        } else {
            Subscriber::Plain {
                _held: builder.wait().map_err(|e| create_error(what(), e))?,
            }
        };
        Ok(Reader {
            inbox,
            shared_waker: Arc::clone(&self.waker),
            _subscriber: subscriber,
            _token: self.announce(token_key, ros_topic)?,
            _message: PhantomData,
        })
    }
}

enum Publisher {
    Plain(zenoh::pubsub::Publisher<'static>),
    Advanced(AdvancedPublisher<'static>),
}

/// Publishes `M` on one key.
pub(crate) struct Writer<M> {
    publisher: Publisher,
    sequence: AtomicI64,
    gid: [u8; 16],
    _token: zenoh::liveliness::LivelinessToken,
    _message: PhantomData<fn(M)>,
}

impl<M: RosMessage> Writer<M> {
    /// Publishes one message with rmw_zenoh's attachment.
    pub(crate) fn write(&self, message: &M) -> std::result::Result<(), String> {
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX));
        let sequence = self.sequence.fetch_add(1, Ordering::Relaxed);
        let attachment = zenoh_ext::z_serialize(&(sequence, now, self.gid));
        let payload = message.encode();
        match &self.publisher {
            Publisher::Plain(p) => p.put(payload).attachment(attachment).wait(),
            Publisher::Advanced(p) => p.put(payload).attachment(attachment).wait(),
        }
        .map_err(|e| e.to_string())
    }
}

/// The samples a subscription holds until taken, as a keep-last history of its depth.
struct Inbox {
    samples: Mutex<VecDeque<Vec<u8>>>,
    depth: usize,
    waker: Mutex<Option<Arc<mio1::Waker>>>,
}

impl Inbox {
    fn push(&self, bytes: Vec<u8>) {
        {
            let mut q = self.samples.lock().unwrap_or_else(PoisonError::into_inner);
            if q.len() == self.depth {
                q.pop_front();
            }
            q.push_back(bytes);
        }
        self.wake();
    }

    fn wake(&self) {
        if let Some(w) = self
            .waker
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .as_ref()
        {
            let _ = w.wake();
        }
    }
}

/// Held only: dropping it undeclares the subscription.
enum Subscriber {
    Plain {
        _held: zenoh::pubsub::Subscriber<()>,
    },
    Advanced {
        _held: AdvancedSubscriber<()>,
    },
}

/// Receives `M` from one key.
pub(crate) struct Reader<M> {
    inbox: Arc<Inbox>,
    shared_waker: Arc<Mutex<Option<Arc<mio1::Waker>>>>,
    _subscriber: Subscriber,
    _token: zenoh::liveliness::LivelinessToken,
    _message: PhantomData<fn() -> M>,
}

impl<M: RosMessage> Reader<M> {
    /// The samples that arrived (at most `limit`), oldest first, decoded.
    pub(crate) fn take(&self, topic: &str, limit: usize) -> Vec<std::result::Result<M, String>> {
        let taken: Vec<Vec<u8>> = {
            let mut q = self
                .inbox
                .samples
                .lock()
                .unwrap_or_else(PoisonError::into_inner);
            let n = q.len().min(limit);
            q.drain(..n).collect()
        };
        taken
            .iter()
            .map(|b| {
                M::decode(b)
                    .map_err(|e| format!("{topic}: a {} that does not decode: {e}", M::NAME))
            })
            .collect()
    }

    /// Wakes `registry`'s poll when samples arrive (and at once if some wait). mio allows
    /// one `Waker` per poll, so the readers of one session share the first one registered,
    /// with its token.
    pub(crate) fn register(
        &self,
        registry: &mio1::Registry,
        token: mio1::Token,
    ) -> std::io::Result<()> {
        let waker = {
            let mut shared = self
                .shared_waker
                .lock()
                .unwrap_or_else(PoisonError::into_inner);
            match shared.as_ref() {
                Some(w) => Arc::clone(w),
                None => {
                    let w = Arc::new(mio1::Waker::new(registry, token)?);
                    *shared = Some(Arc::clone(&w));
                    w
                }
            }
        };
        *self
            .inbox
            .waker
            .lock()
            .unwrap_or_else(PoisonError::into_inner) = Some(waker);
        if !self
            .inbox
            .samples
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .is_empty()
        {
            self.inbox.wake();
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_qos_are_rmw_zenohs() {
        assert_eq!(mangle("/red/odometry"), "%red%odometry");
        assert_eq!(mangle(""), "%");
        // rmw_qos_profile_default differs in nothing; sensor data in reliability and depth.
        assert_eq!(qos_chunk(Qos::Reliable), "::,:,:,:,,");
        assert_eq!(qos_chunk(Qos::Tf), "::,100:,:,:,,");
        assert_eq!(qos_chunk(Qos::SensorData), "2::,5:,:,:,,");
        assert_eq!(qos_chunk(Qos::Latched), ":1:,1:,:,:,,");
    }

    #[test]
    fn zenohs_errors_are_shown_without_their_source_location() {
        let e = "Str(\"unknown key\") at /r/zenoh-1.10.2/src/api/config.rs:86.";
        assert_eq!(message(e), "unknown key");
        let e = "Unsupported file type. Use .json5 at /r/zenoh-config/src/lib.rs:1504.";
        assert_eq!(message(e), "Unsupported file type. Use .json5");
        assert_eq!(
            message("connection refused at port 7447"),
            "connection refused at port 7447"
        );
    }
}
