//! Recording a mission as a ROS 2 bag (CDR encoding, zstd chunks, indexes) and replaying one
//! (streaming read, decompression, CDR decoding, detection, location, fusion); the CDR codec
//! alone on a 640×480 colour image.
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use fruitcount::mission::{MissionOptions, run_mission};
use fruitcount::plan::MissionSpec;
use fruitcount::recording::{image_msgs, write_bag};
use fruitcount::replay::{ReplayOptions, replay};
use fruitcount::ros::RosMessage;
use fruitcount::ros::msg::Image;
use std::hint::black_box;
use std::io::Cursor;

fn record(c: &mut Criterion) {
    let mut grp = c.benchmark_group("record");
    grp.sample_size(10);
    let spec = MissionSpec::parse("Tomato 2 3 8").unwrap();
    let mut options = MissionOptions::scenario("eval_4");
    options.keep_images = true;
    let m = run_mission(&spec, &options).unwrap();
    let (bag, _) = write_bag(&m, "{}", Cursor::new(Vec::new())).unwrap();
    let bytes = bag.into_inner();
    grp.throughput(Throughput::Bytes(bytes.len() as u64));
    grp.bench_function("write_tomato_2_3_8", |b| {
        b.iter(|| {
            write_bag(
                black_box(&m),
                "{}",
                Cursor::new(Vec::with_capacity(bytes.len())),
            )
            .unwrap()
        })
    });
    let path = std::env::temp_dir().join(format!("fruitcount-bench-{}.mcap", std::process::id()));
    std::fs::write(&path, &bytes).unwrap();
    grp.bench_function("replay_tomato_2_3_8", |b| {
        b.iter(|| replay(black_box(&path), &ReplayOptions::default()).unwrap())
    });
    let (rgb, _) = image_msgs(m.frames[0].image.as_ref().unwrap(), 0);
    let encoded = rgb.encode();
    grp.throughput(Throughput::Bytes(encoded.len() as u64));
    grp.bench_function("cdr_encode_image_640x480", |b| {
        b.iter(|| black_box(&rgb).encode())
    });
    grp.bench_function("cdr_decode_image_640x480", |b| {
        b.iter(|| Image::decode(black_box(&encoded)).unwrap())
    });
    grp.finish();
    std::fs::remove_file(&path).unwrap();
}

criterion_group!(benches, record);
criterion_main!(benches);
