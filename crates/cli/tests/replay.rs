//! `fruitcount mission --record`, `fruitcount replay` and `eval --record-dir`: the count
//! survives the round trip, and bad recordings give one error line.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;
use common::*;
use fruitcount::ros::BagWriter;
use fruitcount::ros::msg::{Bytes, Header, Image};

fn json(out: &Output) -> serde_json::Value {
    assert_success(out);
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn record_then_replay_reproduces_the_count() {
    let bag = tmp("eval4.mcap");
    let b = bag.to_str().unwrap();
    let out = fruitcount(&[
        "mission",
        "Tomato",
        "2",
        "3",
        "8",
        "--scenario",
        "eval_4",
        "--record",
        b,
        "--json",
    ]);
    let report = json(&out);
    assert_eq!(report["count"], 11);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.starts_with(&format!("recorded {b}: ")) && err.contains("6 frames"),
        "{err}"
    );

    let r = json(&fruitcount(&["replay", b, "--fruit", "tomato", "--json"]));
    assert_eq!(r["count"], report["count"]);
    assert_eq!(r["recorded_count"], 11);
    assert_eq!(r["frames"].as_array().unwrap().len(), 6);
    let per_bed: Vec<(u64, u64)> = r["per_bed"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| (b["bed"].as_u64().unwrap(), b["count"].as_u64().unwrap()))
        .collect();
    assert_eq!(per_bed, [(2, 7), (3, 4), (8, 0)]);

    // Without its depth images (a recording without a depth camera): the plant plane from the
    // cards' width places the fruit, and the views merge to the same count.
    let c = json(&fruitcount(&[
        "replay",
        b,
        "--fruit",
        "tomato",
        "--no-depth",
        "--json",
    ]));
    assert_eq!(
        (c["count"].clone(), c["depth_topic"].clone()),
        (11.into(), serde_json::Value::Null)
    );
    let per_bed_colour: Vec<(u64, u64)> = c["per_bed"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| (b["bed"].as_u64().unwrap(), b["count"].as_u64().unwrap()))
        .collect();
    assert_eq!(per_bed_colour, per_bed);
    assert!(
        c["frames"]
            .as_array()
            .unwrap()
            .iter()
            .all(|f| f["depth_offset_ms"].is_null())
    );
    assert_usage_error(
        &fruitcount(&[
            "replay",
            b,
            "--no-depth",
            "--depth-topic",
            "/red/camera/depth/image_raw",
        ]),
        "give a depth topic or count without depth, not both",
    );

    // The contact sheet: 6 half-size frames in rows of 3 under a title.
    let sheet = tmp("sheet.png");
    assert_success(&fruitcount(&[
        "replay",
        b,
        "--sheet",
        sheet.to_str().unwrap(),
    ]));
    let img = image::open(&sheet).unwrap();
    assert_eq!((img.width(), img.height()), (8 + 3 * 328, 34 + 2 * 268 + 8));
    let out = fruitcount(&["replay", b, "--sheet", "/nonexistent/dir/s.png"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(out.stdout.is_empty(), "checked before reading");

    let text = fruitcount(&["replay", b]);
    assert_success(&text);
    let text = String::from_utf8_lossy(&text.stdout);
    assert!(text.contains("mission `Tomato 2 3 8`"), "{text}");
    assert!(text.contains("count: 11 distinct fruit"), "{text}");
    assert!(
        text.contains("the recording reported 11 on /fruit_count"),
        "{text}"
    );
}

#[test]
fn the_issue_commands_agree() {
    // `mission Tomato 2 3 8 --record m.mcap` then `replay m.mcap --fruit tomato --json`
    // (the default world: seed 0's random configuration).
    let bag = tmp("m.mcap");
    let b = bag.to_str().unwrap();
    let m = json(&fruitcount(&[
        "mission", "Tomato", "2", "3", "8", "--record", b, "--json",
    ]));
    let r = json(&fruitcount(&["replay", b, "--fruit", "tomato", "--json"]));
    assert_eq!(r["count"], m["count"]);
    assert_eq!(r["recorded_count"], m["count"]);
}

/// A bag of `frames` colour images (of `encoding`) and, optionally, as many depth images.
fn synthetic(name: &str, encoding: &str, with_depth: bool) -> PathBuf {
    let path = tmp(name);
    let mut w = BagWriter::create(&path).unwrap();
    let rgb = w.topic::<Image>("/cam/color").unwrap();
    let depth = w.topic::<Image>("/cam/depth").unwrap();
    for i in 0..3u64 {
        let t = i * 33_000_000;
        let bpp = if encoding == "mono8" { 1 } else { 3 };
        let image = |enc: &str, bpp: u32| Image {
            header: Header::at(t, "cam"),
            height: 48,
            width: 64,
            encoding: enc.into(),
            is_bigendian: 0,
            step: 64 * bpp,
            data: Bytes(vec![90; (48 * 64 * bpp) as usize]),
        };
        w.write(&rgb, t, &image(encoding, bpp)).unwrap();
        if with_depth {
            w.write(&depth, t, &image("32FC1", 4)).unwrap();
        }
    }
    w.finish().unwrap();
    path
}

#[test]
fn a_bag_without_odometry_counts_per_frame() {
    let bag = synthetic("plain.mcap", "bgr8", true);
    let r = json(&fruitcount(&["replay", bag.to_str().unwrap(), "--json"]));
    assert_eq!(r["rgb_topic"], "/cam/color");
    assert_eq!(r["depth_topic"], "/cam/depth");
    assert_eq!(r["count"], serde_json::Value::Null);
    assert_eq!(r["frames"].as_array().unwrap().len(), 3);
    assert_eq!(r["camera_info"], "default");
    let text = fruitcount(&["replay", bag.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&text.stdout).contains("no odometry"));
}

#[test]
fn bad_recordings_give_one_error_line() {
    let missing = fruitcount(&["replay", "/nonexistent/m.mcap"]);
    let err = String::from_utf8_lossy(&missing.stderr);
    assert_eq!(missing.status.code(), Some(1), "{err}");
    assert_eq!(err.lines().count(), 1);
    assert!(err.contains("cannot open /nonexistent/m.mcap"), "{err}");

    let text = tmp("notes.mcap");
    std::fs::write(&text, "just some text\n").unwrap();
    assert_usage_error(
        &fruitcount(&["replay", text.to_str().unwrap()]),
        "is not an MCAP file",
    );
    let empty = tmp("empty.mcap");
    std::fs::write(&empty, "").unwrap();
    assert_usage_error(
        &fruitcount(&["replay", empty.to_str().unwrap()]),
        "it is empty",
    );

    let good = synthetic("good.mcap", "rgb8", true);
    let g = good.to_str().unwrap();
    assert_usage_error(
        &fruitcount(&["replay", g, "--rgb-topic", "/nope"]),
        "no colour topic `/nope`; the file has /cam/color (sensor_msgs/msg/Image)",
    );
    assert_usage_error(
        &fruitcount(&["replay", g, "--depth-topic", "/cam/color"]),
        "unsupported depth encoding `rgb8`",
    );
    assert_usage_error(
        &fruitcount(&["replay", g, "--fruit", "apple"]),
        "fruit: unknown fruit \"apple\"",
    );
    assert_usage_error(
        &fruitcount(&["replay", g, "--pair-tolerance=-1"]),
        "the pair tolerance must be a finite value ≥ 0, not -1",
    );
    let mono = synthetic("mono.mcap", "mono8", true);
    assert_usage_error(
        &fruitcount(&[
            "replay",
            mono.to_str().unwrap(),
            "--rgb-topic",
            "/cam/color",
        ]),
        "unsupported colour encoding `mono8`",
    );
    assert_usage_error(
        &fruitcount(&["replay", mono.to_str().unwrap()]),
        "no colour images",
    );
    let colour_only = synthetic("colour.mcap", "rgb8", false);
    assert_usage_error(
        &fruitcount(&["replay", colour_only.to_str().unwrap()]),
        "colour images on /cam/color but no depth images (sensor_msgs/msg/Image in 32FC1 or \
         16UC1, or compressedDepth); name the topic with --depth-topic, or count colour only with \
         --no-depth",
    );
    // … which counts it.
    let r = json(&fruitcount(&[
        "replay",
        colour_only.to_str().unwrap(),
        "--no-depth",
        "--json",
    ]));
    assert!(!r["frames"].as_array().unwrap().is_empty());

    // Truncated: the frames before the cut are reported, then one error line, exit 2.
    let bag = tmp("full.mcap");
    let b = bag.to_str().unwrap();
    assert_success(&fruitcount(&[
        "mission",
        "Tomato",
        "2",
        "--scenario",
        "eval_4",
        "--record",
        b,
    ]));
    let data = std::fs::read(&bag).unwrap();
    let cut = tmp("cut.mcap");
    std::fs::write(&cut, &data[..data.len() * 2 / 3]).unwrap();
    let out = fruitcount(&["replay", cut.to_str().unwrap(), "--json"]);
    assert_usage_error(&out, "unreadable after");
    let partial: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(partial["stopped"]["messages"].as_u64().unwrap() > 0);
    assert!(!partial["frames"].as_array().unwrap().is_empty());
    // Corrupted inside a compressed chunk.
    let mut bad = data.clone();
    for x in &mut bad[data.len() / 2..data.len() / 2 + 64] {
        *x ^= 0x5a;
    }
    let corrupt = tmp("corrupt.mcap");
    std::fs::write(&corrupt, &bad).unwrap();
    let out = fruitcount(&["replay", corrupt.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_ne!(out.status.code(), Some(0), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.starts_with("error:"), "{err}");

    // Recording into a folder that does not exist fails before flying.
    let out = fruitcount(&[
        "mission",
        "Tomato",
        "2",
        "--record",
        "/nonexistent/dir/m.mcap",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("cannot write /nonexistent/dir/m.mcap"),
        "{err}"
    );
    assert!(out.stdout.is_empty());
}

#[test]
fn eval_records_the_chosen_missions() {
    let dir = tmp("recs");
    std::fs::create_dir_all(&dir).unwrap();
    let results = tmp("recs.jsonl");
    let d = dir.to_str().unwrap();
    let out = fruitcount(&[
        "eval",
        "--missions",
        "3",
        "--seed",
        "4",
        "--jobs",
        "2",
        "--out",
        results.to_str().unwrap(),
        "--record-dir",
        d,
        "--record-missions",
        "1-2",
    ]);
    assert_success(&out);
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["mission_0001.mcap", "mission_0002.mcap"]);
    let lines = std::fs::read_to_string(&results).unwrap();
    for line in lines.lines() {
        let rec: serde_json::Value = serde_json::from_str(line).unwrap();
        let i = rec["index"].as_u64().unwrap();
        if i == 0 {
            continue;
        }
        let bag = dir.join(format!("mission_{i:04}.mcap"));
        let r = json(&fruitcount(&["replay", bag.to_str().unwrap(), "--json"]));
        assert_eq!(r["count"], rec["count"], "mission {i}");
    }
    assert_usage_error(
        &fruitcount(&[
            "eval",
            "--missions",
            "3",
            "--record-dir",
            d,
            "--record-missions",
            "5",
        ]),
        "mission 5 is not among the 3 missions",
    );
    let out = fruitcount(&[
        "eval",
        "--missions",
        "1",
        "--record-dir",
        "/nonexistent/recs",
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no such folder"));
}

#[test]
fn a_bag_whose_lengths_lie_is_an_error_not_an_allocation_of_gigabytes() {
    // Fuzzing found these: a header declaring a 2.9 GB string, a chunk declaring a 2 GB
    // compression name, and a record declaring 488 MB in a 4.5 KB file. The MCAP layer reserves
    // a declared length before it reads; under a 400 MB address-space limit that aborted the
    // process (and the third took 2 s and 480 MB without a limit). And a camera info whose
    // focal length of 6e233 pixels scaled a window to usize::MAX (a panic).
    for (file, what) in [
        (
            "regression_header_string_length.mcap",
            "record 0 (opcode 0x01) is corrupt: a profile string of 2974174493 bytes",
        ),
        (
            "regression_chunk_compression_length.mcap",
            "record 1 (opcode 0x06) is corrupt: a compression name of 2147483392 bytes",
        ),
        (
            "regression_record_beyond_end.mcap",
            "is corrupt: it needs 488243200 more bytes at byte",
        ),
        (
            "regression_camera_info_focal_length.mcap",
            "camera info on /red/camera/color/camera_info: fx = 5.92071404715983e233 is not a focal length",
        ),
    ] {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../fuzz/corpus/mcap/").to_string() + file;
        let out = Command::new("sh")
            .arg("-c")
            .arg(format!(
                "ulimit -v 400000; exec {} replay {path}",
                env!("CARGO_BIN_EXE_fruitcount")
            ))
            .output()
            .unwrap();
        assert_usage_error(&out, what);
        assert!(String::from_utf8_lossy(&out.stderr).contains(&path));
    }
}
