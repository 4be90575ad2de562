//! `fruitcount count`: its reports (text and JSON) on rendered and Gazebo frames, and its bad
//! inputs.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;
use common::*;

/// Renders bed 14 of eval_4 from the west (2 pepper, 2 eggplant) and returns (rgb, depth).
fn rendered(stem: &str) -> (PathBuf, PathBuf) {
    let (rgb, depth) = (tmp(&format!("{stem}.png")), tmp(&format!("{stem}.npy")));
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
    ]);
    assert_success(&out);
    (rgb, depth)
}

#[test]
fn counts_a_rendered_frame_as_text_and_json() {
    let (rgb, depth) = rendered("c14");
    let out = fruitcount(&[
        "count",
        "--rgb",
        rgb.to_str().unwrap(),
        "--depth",
        depth.to_str().unwrap(),
    ]);
    assert_success(&out);
    let text = String::from_utf8_lossy(&out.stdout);
    let first = text.lines().next().unwrap();
    assert!(
        first.starts_with("0 tomato, 2 pepper, 2 eggplant (plant plane at 2.9"),
        "{text}"
    );
    assert_eq!(text.lines().count(), 5, "one line per fruit: {text}");
    assert!(text.lines().skip(1).all(|l| l.trim_start().starts_with("pepper") || l.trim_start().starts_with("eggplant")));

    let out = fruitcount(&[
        "count",
        "--rgb",
        rgb.to_str().unwrap(),
        "--depth",
        depth.to_str().unwrap(),
        "--json",
    ]);
    assert_success(&out);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        v["counts"],
        serde_json::json!({"tomato": 0, "pepper": 2, "eggplant": 2})
    );
    assert_eq!(v["total"], 4);
    let fruits = v["fruits"].as_array().unwrap();
    assert_eq!(fruits.len(), 4);
    for f in fruits {
        for key in [
            "fruit",
            "center_px",
            "area_px",
            "bbox",
            "depth_m",
            "position_m",
        ] {
            assert!(f.get(key).is_some(), "{key} missing in {f}");
        }
        let z = f["position_m"][2].as_f64().unwrap();
        assert!((2.8..3.0).contains(&z), "{f}");
    }

    let out = fruitcount(&[
        "count",
        "--rgb",
        rgb.to_str().unwrap(),
        "--depth",
        depth.to_str().unwrap(),
        "--fruit",
        "Pepper",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["counts"], serde_json::json!({"pepper": 2}));
    assert!(
        v["fruits"]
            .as_array()
            .unwrap()
            .iter()
            .all(|f| f["fruit"] == "pepper")
    );
}

#[test]
fn counts_the_gazebo_frames() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/fixtures/gazebo_frames");
    for (name, line) in [
        ("tomato", "3 tomato, 0 pepper, 0 eggplant"),
        ("eggplant", "0 tomato, 0 pepper, 8 eggplant"),
    ] {
        let out = fruitcount(&[
            "count",
            "--rgb",
            dir.join(format!("{name}_color.png")).to_str().unwrap(),
            "--depth",
            dir.join(format!("{name}_depth.png")).to_str().unwrap(),
        ]);
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.starts_with(line), "{name}: {text}");
    }
}

#[test]
fn bad_inputs_give_one_clear_line() {
    let (rgb, depth) = rendered("bad");
    let (rgb, depth) = (rgb.to_str().unwrap(), depth.to_str().unwrap());
    let missing = tmp("nope.png");
    let out = fruitcount(&[
        "count",
        "--rgb",
        missing.to_str().unwrap(),
        "--depth",
        depth,
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&out.stderr).starts_with("error: cannot read"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    let junk = tmp("junk.png");
    std::fs::write(&junk, b"not an image at all").unwrap();
    assert_usage_error(
        &fruitcount(&["count", "--rgb", junk.to_str().unwrap(), "--depth", depth]),
        "not a readable PNG or JPEG",
    );
    assert_usage_error(
        &fruitcount(&["count", "--rgb", rgb, "--depth", junk.to_str().unwrap()]),
        "not a depth image",
    );
    // Colour used as depth: a PNG, but RGB.
    assert_usage_error(
        &fruitcount(&["count", "--rgb", rgb, "--depth", rgb]),
        "single-channel grey",
    );
    assert_usage_error(
        &fruitcount(&["count", "--rgb", rgb, "--depth", depth, "--fruit", "banana"]),
        "fruit: unknown fruit \"banana\"",
    );

    // Sizes that do not match: a 4x3 depth.
    let small = tmp("small.npy");
    let mut npy = b"\x93NUMPY\x01\x00".to_vec();
    let header = "{'descr': '<f4', 'fortran_order': False, 'shape': (3, 4), }";
    let pad = 64 - (10 + header.len() + 1) % 64;
    let header = format!("{header}{}\n", " ".repeat(pad));
    npy.extend_from_slice(&(header.len() as u16).to_le_bytes());
    npy.extend_from_slice(header.as_bytes());
    npy.extend(std::iter::repeat_n(3.0f32.to_le_bytes(), 12).flatten());
    std::fs::write(&small, npy).unwrap();
    assert_usage_error(
        &fruitcount(&["count", "--rgb", rgb, "--depth", small.to_str().unwrap()]),
        "must have the same size",
    );

    let params = tmp("p.toml");
    std::fs::write(&params, "fruit_min_aera_px = 5\n").unwrap();
    assert_usage_error(
        &fruitcount(&[
            "count",
            "--rgb",
            rgb,
            "--depth",
            depth,
            "--params",
            params.to_str().unwrap(),
        ]),
        "unknown field",
    );
    std::fs::write(&params, "fruit_median_px = 4\n").unwrap();
    assert_usage_error(
        &fruitcount(&[
            "count",
            "--rgb",
            rgb,
            "--depth",
            depth,
            "--params",
            params.to_str().unwrap(),
        ]),
        "fruit_median_px",
    );
}

#[test]
fn counts_a_colour_only_frame() {
    let (rgb, depth) = rendered("rgb_only");
    let with = fruitcount(&[
        "count",
        "--rgb",
        rgb.to_str().unwrap(),
        "--depth",
        depth.to_str().unwrap(),
    ]);
    let without = fruitcount(&["count", "--rgb", rgb.to_str().unwrap()]);
    assert_success(&without);
    let (with, without) = (
        String::from_utf8_lossy(&with.stdout),
        String::from_utf8_lossy(&without.stdout),
    );
    let counts = |t: &str| {
        t.lines()
            .next()
            .unwrap()
            .split(" (")
            .next()
            .unwrap()
            .to_string()
    };
    assert_eq!(counts(&with), counts(&without));
    // The plane from the cards' width (the standard view: the cards' faces 2.95 m away).
    let first = without.lines().next().unwrap();
    let d: f64 = first
        .split("plant plane at ")
        .nth(1)
        .and_then(|r| r.split(" m from the cards' width)").next())
        .unwrap_or_else(|| panic!("{first}"))
        .parse()
        .unwrap();
    assert!((d / 2.95 - 1.0).abs() < 0.04, "{first}");
    assert!(first.starts_with(&counts(&with)) && first.contains("(colour only: "));
    // Each detection says it has no depth of its own.
    assert!(
        without.lines().nth(1).unwrap().ends_with("no depth"),
        "{without}"
    );
}

#[test]
fn params_file_changes_the_result() {
    let (rgb, depth) = rendered("params");
    let params = tmp("strict.toml");
    // A fruit must be 10 000 px: nothing is.
    std::fs::write(&params, "fruit_min_area_px = 10000.0\n").unwrap();
    let out = fruitcount(&[
        "count",
        "--rgb",
        rgb.to_str().unwrap(),
        "--depth",
        depth.to_str().unwrap(),
        "--params",
        params.to_str().unwrap(),
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["total"], 0);
}
