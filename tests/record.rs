//! Missions recorded as ROS 2 bags and replayed: the recording reproduces the mission's count
//! (calm and disturbed), a voided mission still makes a complete file, write failures are
//! errors, and no damaged file makes the reader panic.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use fruitcount::mission::{Mission, MissionOptions, run_mission};
use fruitcount::plan::MissionSpec;
use fruitcount::recording::{self, write_bag};
use fruitcount::replay::{ReplayOptions, replay};
use fruitcount::ros::BagWriter;
use fruitcount::ros::msg::{Bytes, Header, Image, Int32, Odometry, Quaternion, StringMsg};
use proptest::prelude::*;
use std::io::{Cursor, Seek, SeekFrom, Write};
use std::path::PathBuf;

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("fruitcount-record-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn fly(spec: &str, mut options: MissionOptions) -> Mission {
    options.keep_images = true;
    run_mission(&MissionSpec::parse(spec).unwrap(), &options).unwrap()
}

fn round_trip(m: &Mission, name: &str) -> fruitcount::replay::ReplayReport {
    let path = tmp(name);
    let s = recording::write(m, &path).unwrap();
    assert_eq!(s.frames, m.frames.len());
    assert!(s.bytes > 0 && s.messages > m.flight.trace.len() as u64);
    let mut part = path.clone().into_os_string();
    part.push(".part");
    assert!(!PathBuf::from(part).exists(), "the .part file is renamed");
    // A finished file: summary and footer present.
    let data = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&data).unwrap().expect("a summary");
    assert!(!summary.chunk_indexes.is_empty());
    assert_eq!(
        summary.stats.as_ref().unwrap().message_count,
        s.messages,
        "statistics count every message"
    );
    let r = replay(&path, &ReplayOptions::default()).unwrap();
    std::fs::remove_file(&path).unwrap();
    r
}

#[test]
fn replay_reproduces_the_mission_count() {
    let m = fly("Tomato 2 3 8", MissionOptions::scenario("eval_4"));
    assert_eq!(m.report.count, 11);
    let r = round_trip(&m, "eval4.mcap");
    assert_eq!(r.count, Some(m.report.count));
    assert_eq!(r.recorded_count, Some(11));
    assert_eq!(r.mission.as_deref(), Some("Tomato 2 3 8"));
    assert_eq!(r.species, ["tomato"]);
    assert_eq!(
        r.per_bed
            .iter()
            .map(|b| (b.bed, b.count))
            .collect::<Vec<_>>(),
        m.report
            .per_bed
            .iter()
            .map(|b| (b.bed, b.count))
            .collect::<Vec<_>>()
    );
    // Frame by frame the same detections as the mission's.
    assert_eq!(r.frames.len(), m.frames.len());
    let mut by_time: Vec<_> = m.frames.iter().collect();
    by_time.sort_by(|a, b| a.truth.t_s.total_cmp(&b.truth.t_s));
    for (f, g) in r.frames.iter().zip(by_time) {
        assert_eq!(f.detections, g.detections);
        assert_eq!(f.bed, Some(g.bed.get()));
        assert_eq!(f.in_bed, g.located.iter().filter(|l| l.in_bed).count());
    }
    assert_eq!(
        (r.camera_mount.as_str(), r.unpaired),
        ("/tf_static", [0, 0])
    );
}

#[test]
fn replay_reproduces_a_disturbed_mission() {
    // Gusts and odometry noise: fruit are located with the noisy odometry of each frame,
    // which the recording carries at the frame's stamp.
    let m = fly(
        "Eggplant 1 5 9 14",
        MissionOptions::of_choices(None, false, None, 3, 6.0, 0.015).unwrap(),
    );
    let r = round_trip(&m, "noisy.mcap");
    assert_eq!(r.count, Some(m.report.count), "{:?}", r.per_bed);
}

#[test]
fn a_voided_mission_still_makes_a_complete_recording() {
    let mut options = MissionOptions::scenario("eval_4");
    options.flight.referee.time_limit_s = 12.0;
    let m = fly("Tomato 2 3 8", options);
    assert!(m.report.void.is_some());
    assert!(m.frames.len() < 6);
    let r = round_trip(&m, "void.mcap");
    // The count was never reported, so the recording has none; the frames taken are there.
    assert_eq!(r.recorded_count, None);
    assert_eq!(r.frames.len(), m.frames.len());
    assert!(r.stopped.is_none());
}

/// A writer that fails once `limit` bytes are written.
struct Failing {
    inner: Cursor<Vec<u8>>,
    limit: u64,
}

impl Write for Failing {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if self.inner.position() + buf.len() as u64 > self.limit {
            return Err(std::io::Error::new(
                std::io::ErrorKind::StorageFull,
                "no space left",
            ));
        }
        self.inner.write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Seek for Failing {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.inner.seek(pos)
    }
}

#[test]
fn write_failures_are_errors() {
    let m = fly("Tomato 8", MissionOptions::scenario("eval_4"));
    for limit in [0, 100, 50_000, 1_000_000] {
        let w = Failing {
            inner: Cursor::new(Vec::new()),
            limit,
        };
        let e = write_bag(&m, "{}", w).err().expect("the write must fail");
        assert!(e.to_string().contains("no space left"), "{e}");
    }
    // Into a folder that does not exist: an error, and nothing left behind.
    let path = tmp("absent").join("m.mcap");
    let e = recording::write(&m, &path).unwrap_err();
    assert!(!e.is_usage(), "{e}");
    // Without images there is nothing to record.
    let mut m2 = m.clone();
    m2.frames[0].image = None;
    assert!(recording::write(&m2, &tmp("noimg.mcap")).is_err());
    assert!(!tmp("noimg.mcap").exists());
}

/// A small bag: 16×16 frames, odometry, a mission and a count.
fn small_bag() -> Vec<u8> {
    let mut w = BagWriter::new(Cursor::new(Vec::new())).unwrap();
    let mission = w.topic::<StringMsg>(recording::MISSION_TOPIC).unwrap();
    let rgb = w.topic::<Image>(recording::RGB_TOPIC).unwrap();
    let depth = w.topic::<Image>(recording::DEPTH_TOPIC).unwrap();
    let odom = w.topic::<Odometry>(recording::ODOM_TOPIC).unwrap();
    let count = w.topic::<Int32>(recording::COUNT_TOPIC).unwrap();
    w.write(
        &mission,
        0,
        &StringMsg {
            data: "Tomato 2".into(),
        },
    )
    .unwrap();
    for i in 0..4u64 {
        let t = i * 100_000_000;
        let mut o = Odometry {
            header: Header::at(t, "world"),
            ..Default::default()
        };
        o.pose.pose.position.x = 7.0;
        o.pose.pose.position.y = 6.0;
        o.pose.pose.orientation = Quaternion::IDENTITY;
        w.write(&odom, t, &o).unwrap();
        let img = |enc: &str, bpp: u32, fill: u8| Image {
            header: Header::at(t, "red/camera_optical"),
            height: 16,
            width: 16,
            encoding: enc.into(),
            is_bigendian: 0,
            step: 16 * bpp,
            data: Bytes(vec![fill; (16 * 16 * bpp) as usize]),
        };
        w.write(&rgb, t, &img("rgb8", 3, 200)).unwrap();
        w.write(&depth, t, &img("16UC1", 2, 11)).unwrap();
    }
    w.write(&count, 400_000_000, &Int32 { data: 3 }).unwrap();
    w.finish().unwrap().into_inner()
}

#[test]
fn a_small_bag_replays() {
    let path = tmp("small.mcap");
    std::fs::write(&path, small_bag()).unwrap();
    let r = replay(&path, &ReplayOptions::default()).unwrap();
    assert_eq!(r.frames.len(), 4);
    assert_eq!(r.recorded_count, Some(3));
    assert_eq!(r.odom_topic.as_deref(), Some(recording::ODOM_TOPIC));
    assert!(r.stopped.is_none());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    /// Random byte damage and truncation: the reader returns a report or an error, never
    /// panics; a damaged file that still reads reports where it stopped.
    #[test]
    fn damaged_files_never_panic(
        flips in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..8),
        cut in prop::option::of(any::<prop::sample::Index>()),
        case in any::<u64>(),
    ) {
        let mut data = small_bag();
        for (i, x) in &flips {
            let k = i.index(data.len());
            data[k] ^= x | 1;
        }
        if let Some(c) = cut {
            data.truncate(c.index(data.len()));
        }
        let path = tmp(&format!("damaged-{case}.mcap"));
        std::fs::write(&path, &data).unwrap();
        let result = replay(&path, &ReplayOptions::default());
        std::fs::remove_file(&path).unwrap();
        if let Ok(r) = result
            && let Some(s) = &r.stopped
        {
            prop_assert!(s.messages <= 14 && !s.error.is_empty());
        }
    }
}

/// PNG bytes of an image.
fn png(img: image::DynamicImage) -> Vec<u8> {
    let mut out = Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

#[test]
fn compressed_images_replay_like_raw_ones() {
    use fruitcount::recording::{camera_info, nanos, odometry_msg};
    use fruitcount::ros::msg::{CameraInfo, CompressedImage};
    // The mission's frames as image_transport's `compressed` (PNG colour) and
    // `compressedDepth` (16UC1 millimetres; 32FC1 inverse depth for every other frame).
    let m = fly("Tomato 2 3 8", MissionOptions::scenario("eval_4"));
    let path = tmp("compressed.mcap");
    let mut w = BagWriter::create(&path).unwrap();
    let mission = w.topic::<StringMsg>(recording::MISSION_TOPIC).unwrap();
    let rgb = w.topic::<CompressedImage>("/cam/color/compressed").unwrap();
    let depth = w
        .topic::<CompressedImage>("/cam/depth/compressedDepth")
        .unwrap();
    let info = w.topic::<CameraInfo>("/cam/color/camera_info").unwrap();
    let odom = w.topic::<Odometry>(recording::ODOM_TOPIC).unwrap();
    w.write(
        &mission,
        0,
        &StringMsg {
            data: "Tomato 2 3 8".into(),
        },
    )
    .unwrap();
    let k = fruitcount::sim::Camera::default().intrinsics;
    for (i, f) in m.frames.iter().enumerate() {
        let t = nanos(f.truth.t_s);
        let image = f.image.as_ref().unwrap();
        let (wd, ht) = (image.width as u32, image.height as u32);
        let mut o = odometry_msg(&f.odometry);
        o.header.frame_id = "world".into();
        w.write(&odom, t, &o).unwrap();
        w.write(&info, t, &camera_info(&k, t)).unwrap();
        let colour = image::RgbImage::from_raw(wd, ht, image.rgb.clone()).unwrap();
        let header = Header::at(t, "red/camera_optical");
        w.write(
            &rgb,
            t,
            &CompressedImage {
                header: header.clone(),
                format: "rgb8; png compressed rgb8".into(),
                data: Bytes(png(image::DynamicImage::ImageRgb8(colour))),
            },
        )
        .unwrap();
        let (a, b) = (100.0f32, -0.5f32);
        let inverse = i % 2 == 1;
        let values: Vec<u16> = image
            .depth
            .iter()
            .map(|&d| match (d.is_finite(), inverse) {
                (false, _) => 0,
                (true, false) => (d * 1000.0).round() as u16,
                (true, true) => (a / d + b).round() as u16,
            })
            .collect();
        let gray =
            image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_raw(wd, ht, values).unwrap();
        let mut data = Vec::new();
        data.extend_from_slice(&0i32.to_le_bytes());
        data.extend_from_slice(&a.to_le_bytes());
        data.extend_from_slice(&b.to_le_bytes());
        data.extend_from_slice(&png(image::DynamicImage::ImageLuma16(gray)));
        let format = if inverse {
            "32FC1; compressedDepth png"
        } else {
            "16UC1; compressedDepth png"
        };
        w.write(
            &depth,
            t,
            &CompressedImage {
                header,
                format: format.into(),
                data: Bytes(data),
            },
        )
        .unwrap();
    }
    w.finish().unwrap();
    let r = replay(&path, &ReplayOptions::default()).unwrap();
    assert_eq!(r.frames.len(), 6);
    assert_eq!(r.rgb_topic, "/cam/color/compressed");
    assert_eq!(r.camera_info, "/cam/color/camera_info");
    assert_eq!(r.count, Some(m.report.count), "{:?}", r.per_bed);
    // A corrupt compressed image is one clear error.
    let mut bad = BagWriter::create(&tmp("badpng.mcap")).unwrap();
    let t = bad.topic::<CompressedImage>("/c").unwrap();
    bad.write(
        &t,
        0,
        &CompressedImage {
            header: Header::at(0, "c"),
            format: "png".into(),
            data: Bytes(vec![1, 2, 3]),
        },
    )
    .unwrap();
    bad.finish().unwrap();
    let e = replay(&tmp("badpng.mcap"), &ReplayOptions::default()).unwrap_err();
    assert!(
        e.to_string()
            .contains("badpng.mcap: /c: compressed image (`png`)"),
        "{e}"
    );
}
