//! Two participants on loopback: a latched count and VGA images (fragmented samples) cross
//! intact, a sample that does not decode is an error of its own, and two domains do not meet.

use fruitcount_ros::RosMessage;
use fruitcount_ros::dds::{DdsOptions, DiscoveryRange, Participant, Qos, Reader};
use fruitcount_ros::msg::{Header, Image, Int32};
use std::time::{Duration, Instant};

fn local(domain_id: u16) -> DdsOptions {
    DdsOptions {
        domain_id,
        range: DiscoveryRange::Localhost,
    }
}

/// Takes from `reader` until `n` samples arrived or `limit` passed.
fn take_n<M: RosMessage>(
    reader: &mut Reader<M>,
    n: usize,
    limit: Duration,
) -> Vec<Result<M, String>> {
    let start = Instant::now();
    let mut got = Vec::new();
    while got.len() < n && start.elapsed() < limit {
        got.extend(reader.take());
        std::thread::sleep(Duration::from_millis(5));
    }
    got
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
    let start = Instant::now();
    while a.subscriptions("/red/camera/color/image_raw") == 0
        && start.elapsed() < Duration::from_secs(20)
    {
        std::thread::sleep(Duration::from_millis(10));
    }
    let sent: Vec<Image> = (0..3u32)
        .map(|k| Image {
            header: Header::at(u64::from(k) * 33_000_000, "camera"),
            height: 480,
            width: 640,
            encoding: "rgb8".into(),
            is_bigendian: 0,
            step: 1920,
            data: fruitcount_ros::msg::Bytes(
                (0..640 * 480 * 3)
                    .map(|i| (i as u32 * 7 + k) as u8)
                    .collect(),
            ),
        })
        .collect();
    for m in &sent {
        writer.write(m.clone()).unwrap();
    }
    let got = take_n(&mut images, 3, Duration::from_secs(20));
    let got: Vec<Image> = got.into_iter().map(Result::unwrap).collect();
    assert_eq!(got, sent);
}

/// A writer that claims to publish `std_msgs/msg/Int32` but sends eight bytes.
#[derive(Debug, Clone)]
struct Short;

impl fruitcount_ros::Cdr for Short {
    const MIN_SIZE: usize = 8;
    fn write(&self, w: &mut fruitcount_ros::CdrWriter) {
        w.u32(9);
        w.u32(9);
    }
    fn read(r: &mut fruitcount_ros::CdrReader<'_>) -> fruitcount_ros::cdr::Result<Self> {
        r.u32().and_then(|_| r.u32()).map(|_| Short)
    }
}

impl RosMessage for Short {
    const NAME: &'static str = "std_msgs/msg/Int32";
    const DEFINITION: &'static str = "int32 data\n";
}

#[test]
fn a_sample_that_does_not_decode_is_an_error_and_the_next_one_still_arrives() {
    let a = Participant::new(&local(62)).unwrap();
    let b = Participant::new(&local(62)).unwrap();
    let mut reader = b.reader::<Int32>("/mixed", Qos::Reliable).unwrap();
    let bad = a.writer::<Short>("/mixed", Qos::Reliable).unwrap();
    let c = Participant::new(&local(62)).unwrap();
    let good = c.writer::<Int32>("/mixed", Qos::Reliable).unwrap();
    let start = Instant::now();
    while (a.subscriptions("/mixed") == 0 || c.subscriptions("/mixed") == 0)
        && start.elapsed() < Duration::from_secs(20)
    {
        std::thread::sleep(Duration::from_millis(10));
    }
    bad.write(Short).unwrap();
    std::thread::sleep(Duration::from_millis(200));
    good.write(Int32 { data: 5 }).unwrap();
    let got = take_n(&mut reader, 2, Duration::from_secs(20));
    assert_eq!(got.len(), 2, "{got:?}");
    let error = got.iter().find_map(|g| g.as_ref().err()).expect("an error");
    assert!(
        error.starts_with("/mixed: a std_msgs/msg/Int32 that does not decode"),
        "{error}"
    );
    assert!(got.iter().any(|g| g.as_ref().is_ok_and(|m| m.data == 5)));
}

#[test]
fn two_domains_do_not_see_each_other() {
    let a = Participant::new(&local(63)).unwrap();
    let b = Participant::new(&local(64)).unwrap();
    let _w = a.writer::<Int32>("/fruit_count", Qos::Latched).unwrap();
    let _r = b.reader::<Int32>("/fruit_count", Qos::Latched).unwrap();
    let c = Participant::new(&local(63)).unwrap();
    let _r2 = c.reader::<Int32>("/fruit_count", Qos::Latched).unwrap();
    let start = Instant::now();
    while a.subscriptions("/fruit_count") == 0 && start.elapsed() < Duration::from_secs(20) {
        std::thread::sleep(Duration::from_millis(10));
    }
    // The same domain met within the time; the other domain, in that time, not.
    assert_eq!(a.subscriptions("/fruit_count"), 1);
    assert_eq!(b.publishers("/fruit_count"), 0);
}
