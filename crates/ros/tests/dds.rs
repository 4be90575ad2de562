//! Two participants on loopback: a latched count and VGA images (fragmented samples) cross
//! intact, a sample that does not decode is an error of its own, two domains do not meet, and
//! a burst of a deep stream arrives whole.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use fruitcount_ros::dds::{DdsOptions, DiscoveryRange, Participant, Qos};
use fruitcount_ros::msg::{Image, Int32};
mod common;

use common::{Short, assert_bad_then_good, take_n, vga_images, wait_until};
use std::time::{Duration, Instant};

fn local(domain_id: u16) -> DdsOptions {
    DdsOptions {
        domain_id,
        range: DiscoveryRange::Localhost,
        ..DdsOptions::default()
    }
}

#[test]
fn a_latched_message_reaches_a_late_subscriber_and_images_cross_whole() {
    let a = Participant::new(&local(61)).unwrap();
    let count = a.writer::<Int32>("/fruit_count", Qos::Latched).unwrap();
    count.write(Int32 { data: 42 }).unwrap();
    // The subscriber joins after the sample was written.
    let b = Participant::new(&local(61)).unwrap();
    let mut late = b.reader::<Int32>("/fruit_count", Qos::Latched).unwrap();
    let got = take_n(&mut late, 1, Duration::from_secs(20));
    assert_eq!(got.len(), 1, "no latched sample within 20 s");
    assert_eq!(got[0].as_ref().unwrap().data, 42);

    let mut images = b
        .reader::<Image>("/red/camera/color/image_raw", Qos::Reliable)
        .unwrap();
    let writer = a
        .writer::<Image>("/red/camera/color/image_raw", Qos::Reliable)
        .unwrap();
    wait_until(Duration::from_secs(20), || {
        a.subscriptions("/red/camera/color/image_raw") > 0
    });
    let sent = vga_images();
    for m in &sent {
        writer.write(m.clone()).unwrap();
    }
    let got = take_n(&mut images, 3, Duration::from_secs(20));
    let got: Vec<Image> = got.into_iter().map(Result::unwrap).collect();
    assert_eq!(got, sent);
}

#[test]
fn a_sample_that_does_not_decode_is_an_error_and_the_next_one_still_arrives() {
    let a = Participant::new(&local(62)).unwrap();
    let b = Participant::new(&local(62)).unwrap();
    let mut reader = b.reader::<Int32>("/mixed", Qos::Reliable).unwrap();
    let bad = a.writer::<Short>("/mixed", Qos::Reliable).unwrap();
    let c = Participant::new(&local(62)).unwrap();
    let good = c.writer::<Int32>("/mixed", Qos::Reliable).unwrap();
    wait_until(Duration::from_secs(20), || {
        a.subscriptions("/mixed") > 0 && c.subscriptions("/mixed") > 0
    });
    bad.write(Short).unwrap();
    std::thread::sleep(Duration::from_millis(200));
    good.write(Int32 { data: 5 }).unwrap();
    assert_bad_then_good(&take_n(&mut reader, 2, Duration::from_secs(20)));
}

#[test]
fn two_domains_do_not_see_each_other() {
    let a = Participant::new(&local(63)).unwrap();
    let b = Participant::new(&local(64)).unwrap();
    let _w = a.writer::<Int32>("/fruit_count", Qos::Latched).unwrap();
    let _r = b.reader::<Int32>("/fruit_count", Qos::Latched).unwrap();
    let c = Participant::new(&local(63)).unwrap();
    let _r2 = c.reader::<Int32>("/fruit_count", Qos::Latched).unwrap();
    wait_until(Duration::from_secs(20), || {
        a.subscriptions("/fruit_count") > 0
    });
    // The same domain met within the time; the other domain, in that time, not.
    assert_eq!(a.subscriptions("/fruit_count"), 1);
    assert_eq!(b.publishers("/fruit_count"), 0);
}

#[test]
fn a_burst_of_a_sensor_stream_arrives_whole() {
    // The simulator publishes the odometry of several control ticks at once after it renders
    // a frame; the counter interpolates the pose at each frame between samples, so none may
    // be lost to the histories of the writer or the reader.
    assert_eq!(burst_through("/red/odometry", Qos::SensorStream, 60), 60);
}

#[test]
fn a_burst_of_transforms_arrives_whole() {
    // The same burst on /tf, which a tf2 buffer interpolates (tf2_ros's profile, depth 100).
    assert_eq!(burst_through("/tf", Qos::Tf, 60), 60);
}

/// How many of `n` samples written at once, after the two sides matched, arrive in order.
fn burst_through(topic: &str, qos: Qos, n: i32) -> i32 {
    let a = Participant::new(&local(64)).unwrap();
    let b = Participant::new(&local(64)).unwrap();
    let mut reader = b.reader::<Int32>(topic, qos).unwrap();
    let writer = a.writer::<Int32>(topic, qos).unwrap();
    wait_until(Duration::from_secs(20), || a.subscriptions(topic) > 0);
    // Matched once a sample crosses (discovery of the reader's locators can trail its count).
    let mut k = 0;
    while take_n(&mut reader, 1, Duration::from_millis(50)).is_empty() {
        writer.write(Int32 { data: -1 }).unwrap();
        k += 1;
        assert!(k < 400, "no sample crossed in 20 s");
    }
    let _ = take_n(&mut reader, 100, Duration::from_millis(200));
    for data in 0..n {
        writer.write(Int32 { data }).unwrap();
    }
    let mut got = Vec::new();
    let start = Instant::now();
    while got.len() < n as usize && start.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(100));
        got.extend(reader.take().into_iter().map(|m| m.unwrap().data));
    }
    // In order, with none repeated: the count of the samples that arrived.
    assert!(got.windows(2).all(|w| w[0] < w[1]), "{got:?}");
    got.len() as i32
}
