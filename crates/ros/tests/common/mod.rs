//! What the transport tests share, over DDS and over Zenoh.
#![allow(dead_code)]

use fruitcount_ros::RosMessage;
use fruitcount_ros::dds::Reader;
use fruitcount_ros::msg::{Header, Image};
use std::time::{Duration, Instant};

/// Polls `cond` every 10 ms until it holds (true) or `limit` passed (false).
pub fn wait_until(limit: Duration, mut cond: impl FnMut() -> bool) -> bool {
    let start = Instant::now();
    while !cond() {
        if start.elapsed() > limit {
            return false;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    true
}

/// Takes from `reader` until `n` samples arrived or `limit` passed.
pub fn take_n<M: RosMessage>(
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

/// Checks what a reader of `/mixed` took after a [`Short`] and then `Int32 { data: 5 }` were
/// written: the short sample as an error of its own, and the good one still arrived.
pub fn assert_bad_then_good(got: &[Result<fruitcount_ros::msg::Int32, String>]) {
    assert_eq!(got.len(), 2, "{got:?}");
    let error = got.iter().find_map(|g| g.as_ref().err()).expect("an error");
    assert!(
        error.starts_with("/mixed: a std_msgs/msg/Int32 that does not decode"),
        "{error}"
    );
    assert!(got.iter().any(|g| g.as_ref().is_ok_and(|m| m.data == 5)));
}

/// Three VGA `rgb8` images (921 600 bytes each, fragmented on the wire), each with bytes of
/// its own.
pub fn vga_images() -> Vec<Image> {
    (0..3u32)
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
        .collect()
}

/// A writer that claims to publish `std_msgs/msg/Int32` (the same type hash) but sends eight
/// bytes.
#[derive(Debug, Clone)]
pub struct Short;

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
