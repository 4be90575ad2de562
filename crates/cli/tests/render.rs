//! `fruitcount render`: its files, its report line and its bad inputs.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;
use common::*;

#[test]
fn renders_a_bed_side_to_png_npy_and_truth() {
    let (rgb, depth, truth) = (tmp("a.png"), tmp("a.npy"), tmp("a.json"));
    let out = fruitcount(&[
        "render",
        "--bed",
        "14",
        "--side",
        "west",
        "--scenario",
        "eval_4",
        "--rgb",
        rgb.to_str().unwrap(),
        "--depth",
        depth.to_str().unwrap(),
        "--truth",
        truth.to_str().unwrap(),
    ]);
    assert_success(&out);
    let line = String::from_utf8_lossy(&out.stdout);
    assert!(
        line.starts_with("rendered eval_4 from (6.80, 13.50, 4.55) yaw 0.00:"),
        "{line}"
    );
    // The PNG: 640x480 RGB.
    let png = std::fs::read(&rgb).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(u32::from_be_bytes(png[16..20].try_into().unwrap()), 640);
    assert_eq!(u32::from_be_bytes(png[20..24].try_into().unwrap()), 480);
    // The depth: float32 (480, 640) with NaN where nothing is in range.
    let npy = std::fs::read(&depth).unwrap();
    let header = String::from_utf8_lossy(&npy[10..128]);
    assert!(
        header.contains("'descr': '<f4'") && header.contains("(480, 640)"),
        "{header}"
    );
    // The truth: the bed's plants' fruit, located, with pixel counts.
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(&truth).unwrap()).unwrap();
    let fruits = json["fruits"].as_array().unwrap();
    let on_bed: Vec<_> = fruits.iter().filter(|f| f["bed"] == 14).collect();
    // eval_4 bed 14: eggplant_7 (1), pepper_7 (3 seen of 4 from its +y side)... all visible
    // fruit of the bed's west faces, each with its fields.
    assert!(!on_bed.is_empty());
    for f in fruits {
        for key in [
            "species", "id", "pixel", "pixels", "world", "bed", "slot", "bbox",
        ] {
            assert!(f.get(key).is_some(), "{key} missing in {f}");
        }
        let [u, v] = [
            f["pixel"][0].as_f64().unwrap(),
            f["pixel"][1].as_f64().unwrap(),
        ];
        assert!((0.0..640.0).contains(&u) && (0.0..480.0).contains(&v));
    }
    assert_eq!(json["scenario"], "eval_4");
    assert!(json["counts"]["tomato"].as_u64().is_some());
}

#[test]
fn renders_an_explicit_pose_and_random_worlds() {
    let rgb = tmp("p.png");
    let out = fruitcount(&[
        "render",
        "--pose",
        "7,13.5,4.5,0",
        "--seed",
        "3",
        "--rgb",
        rgb.to_str().unwrap(),
    ]);
    assert_success(&out);
    assert!(String::from_utf8_lossy(&out.stdout).contains("rendered organisers:3"));
    let out = fruitcount(&[
        "render",
        "--pose",
        "13,6,2,-3.14",
        "--seed",
        "3",
        "--procedural",
        "--rgb",
        rgb.to_str().unwrap(),
    ]);
    assert_success(&out);
    assert!(String::from_utf8_lossy(&out.stdout).contains("rendered procedural:3"));
}

#[test]
fn bad_inputs_are_one_clear_line() {
    let rgb = tmp("bad.png");
    let rgb = rgb.to_str().unwrap();
    assert_usage_error(
        &fruitcount(&["render", "--bed", "0", "--side", "west", "--rgb", rgb]),
        "bed 0 does not exist",
    );
    assert_usage_error(
        &fruitcount(&["render", "--bed", "28", "--side", "east", "--rgb", rgb]),
        "bed 28 does not exist",
    );
    assert_usage_error(
        &fruitcount(&[
            "render",
            "--bed",
            "3",
            "--side",
            "west",
            "--scenario",
            "eval_9",
            "--rgb",
            rgb,
        ]),
        "unknown scenario `eval_9`",
    );
    assert_usage_error(
        &fruitcount(&["render", "--pose", "30,5,2,0", "--rgb", rgb]),
        "outside the arena",
    );
    assert_usage_error(
        &fruitcount(&["render", "--pose", "3,3,2,0", "--rgb", rgb]),
        "inside an obstacle (post)",
    );
    assert_usage_error(
        &fruitcount(&["render", "--pose", "4,6,0.5,0", "--rgb", rgb]),
        "inside an obstacle (tray of bed 1)",
    );
    assert_usage_error(
        &fruitcount(&["render", "--pose", "1,2,three,0", "--rgb", rgb]),
        "is not x,y,z,yaw",
    );
    assert_usage_error(
        &fruitcount(&["render", "--pose", "1,2,3", "--rgb", rgb]),
        "has 3 numbers",
    );
    assert_usage_error(
        &fruitcount(&["render", "--bed", "3", "--side", "west"]),
        "nothing to write",
    );
    assert_usage_error(
        &fruitcount(&["render", "--bed", "3", "--side", "north", "--rgb", rgb]),
        "side: unknown side `north`",
    );
    assert_usage_error(
        &fruitcount(&[
            "render",
            "--bed",
            "3",
            "--side",
            "west",
            "--scenario",
            "eval_1",
            "--seed",
            "2",
            "--rgb",
            rgb,
        ]),
        "give a scenario or a seed of a generated world, not both",
    );
    assert_usage_error(
        &fruitcount(&[
            "render",
            "--bed",
            "3",
            "--side",
            "west",
            "--procedural",
            "--rgb",
            rgb,
        ]),
        "procedural plants need a seed",
    );
    assert_clap_error(&fruitcount(&["render", "--rgb", rgb]), "required");
    assert_clap_error(
        &fruitcount(&["render", "--bed", "3", "--rgb", rgb]),
        "--side",
    );
    // A scenario file that is not valid.
    let bad = tmp("bad.toml");
    std::fs::write(
        &bad,
        "[[plant]]\nbed = 2\nslot = 7\nmodel = \"tomato_1\"\nyaw = 0.0\n",
    )
    .unwrap();
    assert_usage_error(
        &fruitcount(&[
            "render",
            "--bed",
            "2",
            "--side",
            "west",
            "--scenario",
            bad.to_str().unwrap(),
            "--rgb",
            rgb,
        ]),
        "slot 7 does not exist",
    );
    // An unwritable output is a system error (exit 1), still one line.
    let out = fruitcount(&[
        "render",
        "--bed",
        "2",
        "--side",
        "west",
        "--rgb",
        "/nonexistent-dir/x.png",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.starts_with("error: cannot write /nonexistent-dir/x.png"),
        "{err}"
    );
}

#[test]
fn the_same_command_twice_writes_identical_files() {
    let (a, b) = (tmp("same_a.png"), tmp("same_b.png"));
    for p in [&a, &b] {
        let out = fruitcount(&[
            "render",
            "--bed",
            "5",
            "--side",
            "east",
            "--seed",
            "11",
            "--rgb",
            p.to_str().unwrap(),
        ]);
        assert_success(&out);
    }
    assert_eq!(std::fs::read(a).unwrap(), std::fs::read(b).unwrap());
}

#[test]
fn a_camera_profile_changes_the_frame_and_ideal_does_not() {
    let render = |name: &str, extra: &[&str]| -> Vec<u8> {
        let path = tmp(name);
        let mut args = vec![
            "render",
            "--bed",
            "14",
            "--side",
            "west",
            "--scenario",
            "eval_4",
            "--rgb",
            path.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        assert_success(&fruitcount(&args));
        std::fs::read(path).unwrap()
    };
    let today = render("cam_none.png", &[]);
    // The shipped ideal profile, by name and by file, is today's camera byte for byte.
    let ideal_file = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/cameras/ideal.toml");
    assert_eq!(render("cam_ideal.png", &["--camera", "ideal"]), today);
    assert_eq!(
        render("cam_ideal_file.png", &["--camera", ideal_file]),
        today
    );
    // A moving harsh camera, and a RealSense D435 (848x480).
    let harsh = render(
        "cam_harsh.png",
        &["--camera", "harsh", "--velocity", "0,1.4,0"],
    );
    assert_ne!(harsh, today);
    let d435 = render("cam_d435.png", &["--camera", "realsense_d435"]);
    assert_eq!(u32::from_be_bytes(d435[16..20].try_into().unwrap()), 848);
    assert_eq!(u32::from_be_bytes(d435[20..24].try_into().unwrap()), 480);
}

#[test]
fn bad_camera_profiles_name_the_file_line_and_key() {
    let rgb = tmp("cam_bad.png");
    let rgb = rgb.to_str().unwrap();
    let base = ["render", "--bed", "3", "--side", "west", "--rgb", rgb];
    let profile = |name: &str, text: &str| -> String {
        let p = tmp(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let run = |extra: &[&str]| {
        let mut a = base.to_vec();
        a.extend_from_slice(extra);
        fruitcount(&a)
    };
    let negative = profile("neg.toml", "name = \"x\"\nexposure_time_s = -0.01\n");
    assert_usage_error(
        &run(&["--camera", &negative]),
        &format!("{negative} is not valid: line 2: `exposure_time_s` must be 0..=1 seconds"),
    );
    let unknown = profile("unknown.toml", "\n\nshutter = 1\n");
    assert_usage_error(
        &run(&["--camera", &unknown]),
        &format!("{unknown} is not valid: line 3, column 1: unknown field `shutter`"),
    );
    let range = profile("range.toml", "jpeg_quality = 101\n");
    assert_usage_error(
        &run(&["--camera", &range]),
        "line 1: `jpeg_quality` must be 1..=100, or 0 for no re-encoding",
    );
    assert_usage_error(
        &run(&["--camera", "fisheye"]),
        "camera `fisheye` is neither a shipped profile (ideal, realsense_d435, harsh) nor a file",
    );
    assert_usage_error(
        &run(&["--velocity", "1,x,0"]),
        "velocity `1,x,0` is not x,y,z (three numbers)",
    );
}

#[test]
fn coco_boxes_are_the_truths_fruit() {
    let (rgb, truth, coco) = (tmp("coco.png"), tmp("coco_truth.json"), tmp("coco.json"));
    let out = fruitcount(&[
        "render",
        "--bed",
        "5",
        "--side",
        "west",
        "--scenario",
        "eval_1",
        "--rgb",
        rgb.to_str().unwrap(),
        "--truth",
        truth.to_str().unwrap(),
        "--coco",
        coco.to_str().unwrap(),
    ]);
    assert_success(&out);
    let t: serde_json::Value = serde_json::from_slice(&std::fs::read(&truth).unwrap()).unwrap();
    let c: serde_json::Value = serde_json::from_slice(&std::fs::read(&coco).unwrap()).unwrap();
    assert_eq!(c["images"][0]["file_name"], "coco.png");
    assert_eq!(
        (
            c["images"][0]["width"].as_u64(),
            c["images"][0]["height"].as_u64()
        ),
        (Some(640), Some(480))
    );
    let names: Vec<&str> = c["categories"]
        .as_array()
        .unwrap()
        .iter()
        .map(|k| k["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["tomato", "pepper", "eggplant"]);
    let fruits = t["fruits"].as_array().unwrap();
    let boxes = c["annotations"].as_array().unwrap();
    // The truth rule: a detector must count the plant plane's (3 m away) whole fruit of at
    // least 150 px, may count its others of at least 30 px (`iscrowd`), and must not count the
    // rest, which the labels leave out.
    let (mut must_n, mut may_n) = (0, 0);
    for f in fruits {
        let fb: Vec<u64> = f["bbox"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap())
            .collect();
        let px = f["pixels"].as_u64().unwrap();
        let near = f["depth_m"].as_f64().is_some_and(|d| (d - 3.0).abs() < 1.0);
        let whole = fb[0] > 0 && fb[1] > 0 && fb[2] + 1 < 640 && fb[3] + 1 < 480;
        let must = near && whole && px >= 150;
        let may = !must && near && px >= 30;
        let a = boxes
            .iter()
            .find(|a| a["attributes"]["fruit_id"] == f["id"]);
        let Some(a) = a else {
            assert!(!must && !may, "{f} has no box");
            continue;
        };
        assert!(must || may, "{f} must not be counted but has a box");
        (must_n, may_n) = (must_n + usize::from(must), may_n + usize::from(may));
        let b: Vec<u64> = a["bbox"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap())
            .collect();
        assert_eq!(b, [fb[0], fb[1], fb[2] - fb[0] + 1, fb[3] - fb[1] + 1]);
        assert_eq!(a["area"], f["pixels"]);
        let cat = a["category_id"].as_u64().unwrap() as usize;
        assert_eq!(names[cat - 1], f["species"].as_str().unwrap());
        assert!(b[2] * b[3] >= a["area"].as_u64().unwrap());
        assert_eq!(a["iscrowd"], u64::from(may), "{a}");
        assert_eq!(a["attributes"]["count"], if must { "must" } else { "may" });
    }
    assert_eq!(boxes.len(), must_n + may_n);
    // The frame shows fruit to count and fruit of the shelves behind, left out.
    assert!(must_n > 0 && fruits.len() > boxes.len());
}
