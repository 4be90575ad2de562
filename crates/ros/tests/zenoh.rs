//! The same participants over Zenoh (rmw_zenoh's conventions), through a Zenoh router on
//! loopback started by the test: a latched count reaches a late subscriber, VGA images cross
//! whole, a sample that does not decode is an error of its own, the graph counts the other
//! sessions' endpoints, two domains do not meet, and the keys and attachments are
//! rmw_zenoh's (read with a plain Zenoh subscriber).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use fruitcount_ros::RosMessage;
use fruitcount_ros::dds::{DdsOptions, DiscoveryRange, Middleware, Participant, Qos};
use fruitcount_ros::dds::{ZenohOptions, parse_middleware};
use fruitcount_ros::msg::{Image, Int32};
use std::sync::{Arc, Mutex};
mod common;

use common::{Short, assert_bad_then_good, take_n, vga_images, wait_until};
use std::time::{Duration, Instant};
use zenoh::Wait;

/// A Zenoh router on a free loopback port, as `rmw_zenohd` is for ROS 2 nodes.
fn router() -> (zenoh::Session, u16) {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", "\"router\"").unwrap();
    c.insert_json5("listen/endpoints", &format!("[\"tcp/127.0.0.1:{port}\"]"))
        .unwrap();
    c.insert_json5("scouting/multicast/enabled", "false")
        .unwrap();
    (zenoh::open(c).wait().unwrap(), port)
}

fn over_zenoh(domain_id: u16, port: u16) -> DdsOptions {
    DdsOptions {
        domain_id,
        range: DiscoveryRange::Localhost,
        middleware: Middleware::Zenoh,
        zenoh: ZenohOptions {
            session_config: None,
            overrides: Some(format!(
                "connect/endpoints=[\"tcp/127.0.0.1:{port}\"];listen/endpoints=[\"tcp/127.0.0.1:0\"]"
            )),
        },
    }
}

#[test]
fn rmw_zenoh_is_chosen_as_ros_2_chooses_it() {
    let env = |k: &str| (k == "RMW_IMPLEMENTATION").then(|| "rmw_zenoh_cpp".to_string());
    let o = DdsOptions::from_vars(env).unwrap();
    assert_eq!(o.middleware, Middleware::Zenoh);
    assert_eq!(o.to_string(), "domain 0 over Zenoh");
    let bad = |k: &str| (k == "RMW_IMPLEMENTATION").then(|| "rmw_iceoryx_cpp".to_string());
    let e = DdsOptions::from_vars(bad).unwrap_err().to_string();
    assert!(
        e.starts_with("RMW_IMPLEMENTATION=rmw_iceoryx_cpp: expected rmw_zenoh_cpp"),
        "{e}"
    );
    assert_eq!(parse_middleware(""), Ok(Middleware::Dds));
    // A broken override is refused when the session opens, naming the pair.
    let mut o = over_zenoh(3, 1);
    o.zenoh.overrides = Some("connect/endpoints".into());
    let e = Participant::new(&o).unwrap_err().to_string();
    assert!(
        e.contains("ZENOH_CONFIG_OVERRIDE: `connect/endpoints` is not key=value"),
        "{e}"
    );
    // No router at the endpoint: the participant joins, and says why it may find nobody.
    let closed = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let alone = Participant::new(&over_zenoh(3, closed)).unwrap();
    let w = alone.warning().expect("a warning").to_string();
    assert!(
        w.starts_with(&format!(
            "no Zenoh router reached at [\"tcp/127.0.0.1:{closed}\"]"
        )),
        "{w}"
    );
    let (_router, port) = router();
    assert_eq!(
        Participant::new(&over_zenoh(3, port)).unwrap().warning(),
        None
    );
    o.zenoh.overrides = None;
    o.zenoh.session_config = Some("/nonexistent/zenoh.json5".into());
    let e = Participant::new(&o).unwrap_err().to_string();
    assert!(
        e.starts_with("ZENOH_SESSION_CONFIG_URI=/nonexistent/zenoh.json5"),
        "{e}"
    );
    assert!(!e.contains(".rs:"), "{e}");
    o.zenoh.session_config = None;
    o.zenoh.overrides = Some("nonsense/key=1".into());
    let e = Participant::new(&o).unwrap_err().to_string();
    assert_eq!(e, "ZENOH_CONFIG_OVERRIDE: `nonsense/key=1`: unknown key");
}

#[test]
fn a_latched_count_reaches_a_late_subscriber_and_images_cross_whole_over_zenoh() {
    let (_router, port) = router();
    let a = Participant::new(&over_zenoh(61, port)).unwrap();
    let count = a.writer::<Int32>("/fruit_count", Qos::Latched).unwrap();
    count.write(Int32 { data: 42 }).unwrap();
    // The subscriber joins after the sample was written: the publisher's cache answers it.
    let b = Participant::new(&over_zenoh(61, port)).unwrap();
    let mut late = b.reader::<Int32>("/fruit_count", Qos::Latched).unwrap();
    let got = take_n(&mut late, 1, Duration::from_secs(20));
    assert_eq!(got.len(), 1, "no latched sample within 20 s");
    assert_eq!(got[0].as_ref().unwrap().data, 42);

    let topic = "/red/camera/color/image_raw";
    let mut images = b.reader::<Image>(topic, Qos::SensorData).unwrap();
    // Several readers wake one poll (mio allows one waker a poll: they share it).
    let mut poll = fruitcount_ros::dds::mio1::Poll::new().unwrap();
    late.register(poll.registry(), fruitcount_ros::dds::mio1::Token(0))
        .unwrap();
    images
        .register(poll.registry(), fruitcount_ros::dds::mio1::Token(1))
        .unwrap();
    let writer = a.writer::<Image>(topic, Qos::SensorData).unwrap();
    assert!(
        wait_until(Duration::from_secs(20), || a.subscriptions(topic) == 1
            && b.publishers(topic) == 1),
        "the graph did not show the other session's endpoints"
    );
    // Its own endpoints are not counted.
    assert_eq!(a.publishers(topic), 0);
    let sent = vga_images();
    for m in &sent {
        writer.write(m.clone()).unwrap();
    }
    let mut events = fruitcount_ros::dds::mio1::Events::with_capacity(4);
    poll.poll(&mut events, Some(Duration::from_secs(20)))
        .unwrap();
    assert!(!events.is_empty(), "the poll did not wake within 20 s");
    let got = take_n(&mut images, 3, Duration::from_secs(20));
    let got: Vec<Image> = got.into_iter().map(Result::unwrap).collect();
    assert_eq!(got, sent);
    // A reader that is dropped leaves the graph.
    drop(images);
    assert!(wait_until(Duration::from_secs(20), || a
        .subscriptions(topic)
        == 0));
}

#[test]
fn a_zenoh_sample_that_does_not_decode_is_an_error_and_other_domains_do_not_meet() {
    let (_router, port) = router();
    let a = Participant::new(&over_zenoh(62, port)).unwrap();
    let b = Participant::new(&over_zenoh(62, port)).unwrap();
    let other = Participant::new(&over_zenoh(63, port)).unwrap();
    let mut reader = b.reader::<Int32>("/mixed", Qos::Reliable).unwrap();
    let mut elsewhere = other.reader::<Int32>("/mixed", Qos::Reliable).unwrap();
    let bad = a.writer::<Short>("/mixed", Qos::Reliable).unwrap();
    let good = a.writer::<Int32>("/mixed", Qos::Reliable).unwrap();
    assert!(wait_until(Duration::from_secs(20), || a
        .subscriptions("/mixed")
        == 1));
    bad.write(Short).unwrap();
    good.write(Int32 { data: 5 }).unwrap();
    assert_bad_then_good(&take_n(&mut reader, 2, Duration::from_secs(20)));
    // Domain 63 saw nothing of domain 62 in that time.
    assert!(elsewhere.take().is_empty());
    assert_eq!(other.publishers("/mixed"), 0);
}

#[test]
fn keys_tokens_and_attachments_are_rmw_zenohs() {
    let (router, port) = router();
    // (key, payload, attachment) of every sample the router routes in domain 5.
    type Seen = Vec<(String, Vec<u8>, Vec<u8>)>;
    let seen: Arc<Mutex<Seen>> = Arc::default();
    let into = Arc::clone(&seen);
    let _sub = router
        .declare_subscriber("5/**")
        .callback(move |s| {
            into.lock().unwrap().push((
                s.key_expr().to_string(),
                s.payload().to_bytes().into_owned(),
                s.attachment()
                    .map(|a| a.to_bytes().into_owned())
                    .unwrap_or_default(),
            ));
        })
        .wait()
        .unwrap();
    let a = Participant::new(&over_zenoh(5, port)).unwrap();
    let w = a.writer::<Int32>("/fruit_count", Qos::Reliable).unwrap();
    // The graph: every token under the domain, once they have spread to the router.
    let mut keys: Vec<String> = Vec::new();
    let start = Instant::now();
    while keys.len() < 2 && start.elapsed() < Duration::from_secs(20) {
        let replies = router.liveliness().get("@ros2_lv/5/**").wait().unwrap();
        keys = std::iter::from_fn(|| replies.recv_timeout(Duration::from_secs(5)).ok().flatten())
            .filter_map(|r| r.result().ok().map(|s| s.key_expr().to_string()))
            .collect();
        std::thread::sleep(Duration::from_millis(20));
    }
    let hash = "RIHS01_b6578ded3c58c626cfe8d1a6fb6e04f706f97e9f03d2727c9ff4e74b1cef0deb";
    assert!(
        keys.iter().any(|k| k.ends_with(&format!(
            "/MP/%/%/{}/%fruit_count/std_msgs::msg::dds_::Int32_/{hash}/::,:,:,:,,",
            k.split('/').nth(8).unwrap_or("")
        ))),
        "{keys:?}"
    );
    assert!(
        keys.iter().any(|k| k.contains("/0/0/NN/%/%/fruitcount_")),
        "{keys:?}"
    );
    for k in 0..2 {
        w.write(Int32 { data: 7 + k }).unwrap();
    }
    assert!(wait_until(Duration::from_secs(20), || seen
        .lock()
        .unwrap()
        .len()
        == 2));
    let seen = seen.lock().unwrap();
    for (k, (key, payload, attachment)) in seen.iter().enumerate() {
        assert_eq!(
            key,
            &format!("5/fruit_count/std_msgs::msg::dds_::Int32_/{hash}")
        );
        // CDR_LE with its encapsulation header, as a recording holds it.
        assert_eq!(payload, &Int32 { data: 7 + k as i32 }.encode());
        // Sequence number, source time (ns), then the 16-byte gid with its length.
        assert_eq!(attachment.len(), 8 + 8 + 1 + 16);
        let sequence = i64::from_le_bytes(attachment[..8].try_into().unwrap());
        assert_eq!(sequence, k as i64 + 1);
        let t = i64::from_le_bytes(attachment[8..16].try_into().unwrap());
        assert!(t > 1_700_000_000_000_000_000, "{t}");
        assert_eq!(attachment[16], 16);
    }
}
