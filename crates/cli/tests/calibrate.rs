//! `fruitcount calibrate`: labelled photos (rendered, with `render --coco`) in, a parameters
//! file and a per-photo report out; every bad input is one `error:` line naming the file and the
//! entry, and writes nothing.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

mod common;
use common::*;
use serde_json::{Value, json};
use std::path::Path;

/// Renders `views` (scenario, bed, side) into `dir` as PNG + COCO, and merges the labels.
fn photos(dir: &Path, views: &[(&str, &str, &str)]) -> Value {
    std::fs::create_dir_all(dir).unwrap();
    let (mut images, mut annotations) = (Vec::new(), Vec::new());
    let mut categories = Value::Null;
    for (i, (scenario, bed, side)) in views.iter().enumerate() {
        let (png, coco) = (
            dir.join(format!("p{i}.png")),
            dir.join(format!("p{i}.json")),
        );
        let out = fruitcount(&[
            "render",
            "--scenario",
            scenario,
            "--bed",
            bed,
            "--side",
            side,
            "--rgb",
            png.to_str().unwrap(),
            "--coco",
            coco.to_str().unwrap(),
        ]);
        assert_success(&out);
        let c: Value = serde_json::from_slice(&std::fs::read(&coco).unwrap()).unwrap();
        let mut im = c["images"][0].clone();
        im["id"] = json!(i + 1);
        images.push(im);
        for a in c["annotations"].as_array().unwrap() {
            let mut a = a.clone();
            a["image_id"] = json!(i + 1);
            a["id"] = json!(annotations.len() + 1);
            annotations.push(a);
        }
        categories = c["categories"].clone();
    }
    json!({"images": images, "categories": categories, "annotations": annotations})
}

fn write(path: &Path, v: &Value) -> String {
    std::fs::write(path, v.to_string()).unwrap();
    path.to_str().unwrap().to_string()
}

/// `fruitcount calibrate --images DIR --labels LABELS --out OUT EXTRA...`.
fn calibrate(dir: &Path, labels: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "calibrate",
        "--images",
        dir.to_str().unwrap(),
        "--labels",
        labels.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    fruitcount(&args)
}

const VIEWS: [(&str, &str, &str); 3] = [
    ("eval_1", "5", "west"),
    ("eval_4", "20", "west"),
    ("eval_2", "9", "east"),
];

#[test]
fn calibrates_rendered_photos_and_the_file_counts_them() {
    let dir = tmp("calibrate-ok");
    let labels = photos(&dir, &VIEWS);
    let labels_path = write(&dir.join("labels.json"), &labels);
    let toml = dir.join("detector.toml");
    let out = calibrate(&dir, labels_path.as_ref(), &toml, &[]);
    assert_success(&out);
    let text = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<&str> = text.lines().collect();
    assert!(lines[0].starts_with("calibrated on 3 photos ("), "{text}");
    assert!(lines[1].starts_with("  scene: bed"), "{text}");
    for i in 0..3 {
        assert!(text.contains(&format!("  p{i}.png ")), "{text}");
    }
    assert!(
        text.contains("mean absolute count error: 0.00 -> 0.00 fruit per photo"),
        "{text}"
    );
    assert!(lines.last().unwrap().starts_with("wrote "), "{text}");
    // The file is a parameters file that `count` takes, and it counts the photos as labelled.
    let written = std::fs::read_to_string(&toml).unwrap();
    assert!(written.starts_with("# Detector parameters written by `fruitcount calibrate`"));
    let counted = fruitcount(&[
        "count",
        "--rgb",
        dir.join("p1.png").to_str().unwrap(),
        "--params",
        toml.to_str().unwrap(),
        "--json",
    ]);
    assert_success(&counted);
    let c: Value = serde_json::from_slice(&counted.stdout).unwrap();
    let must = labels["annotations"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|a| a["image_id"] == 2 && a["iscrowd"] == 0)
        .count();
    assert_eq!(c["total"].as_u64().unwrap() as usize, must);
    // --json: the same report as one object.
    let out = calibrate(&dir, labels_path.as_ref(), &toml, &["--json"]);
    assert_success(&out);
    let j: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["photos"].as_array().unwrap().len(), 3);
    assert_eq!(j["scene"], "bed");
    assert_eq!(j["mean_error"], 0.0);
    assert!(j["params"]["tomato"]["h_min"].is_u64());
}

#[test]
fn bad_labels_are_one_line_naming_the_file_and_entry_and_write_nothing() {
    let dir = tmp("calibrate-bad");
    let good = photos(&dir, &VIEWS[..1]);
    let toml = dir.join("never.toml");
    let run = |labels: &Value, extra: &[&str]| {
        let path = write(&dir.join("bad.json"), labels);
        let out = calibrate(&dir, path.as_ref(), &toml, extra);
        assert!(!toml.exists(), "nothing is written on failure");
        out
    };
    let with = |f: &dyn Fn(&mut Value)| {
        let mut v = good.clone();
        f(&mut v);
        v
    };
    assert_usage_error(
        &run(&with(&|v| v["images"] = json!([])), &[]),
        "bad.json: names no image",
    );
    assert_usage_error(
        &run(
            &with(&|v| v["images"][0]["file_name"] = json!("gone.png")),
            &[],
        ),
        "bad.json: image 1 (`gone.png`) is not in",
    );
    assert_usage_error(
        &run(&with(&|v| v["images"][0]["width"] = json!(320)), &[]),
        "is 640x480, not the 320x480 the labels give",
    );
    assert_usage_error(
        &run(
            &with(&|v| v["annotations"][0]["bbox"] = json!([630, 10, 20, 20])),
            &[],
        ),
        "annotation 1 (image `p0.png`, 640x480): the box [630, 10, 20, 20] is not inside the image",
    );
    assert_usage_error(
        &run(&with(&|v| v["annotations"][0]["image_id"] = json!(9)), &[]),
        "annotation 1: image_id 9 names no image",
    );
    assert_usage_error(
        &run(
            &with(&|v| v["annotations"][0]["category_id"] = json!(7)),
            &[],
        ),
        "annotation 1: category_id 7 names no category",
    );
    assert_usage_error(
        &run(&with(&|v| v["categories"][0]["name"] = json!("ripe")), &[]),
        "category `ripe` (id 1) maps to no species: give --map ripe=tomato",
    );
    assert_usage_error(
        &run(
            &with(&|v| v["categories"][0]["name"] = json!("ripe")),
            &["--map", "ripe=banana"],
        ),
        "--map ripe=banana: `banana` is no species",
    );
    assert_usage_error(
        &run(&good, &["--map", "leaf=tomato"]),
        "has no category `leaf` (it has: tomato, pepper, eggplant)",
    );
    assert_usage_error(
        &run(&good, &["--map", "ripe"]),
        "--map ripe: expected CATEGORY=SPECIES",
    );
    assert_usage_error(
        &run(&with(&|v| v["annotations"] = json!([])), &[]),
        "image 1 (`p0.png`) has no box of a species",
    );
    // A species mapped by hand must have a box to learn from (the first view shows peppers
    // only).
    assert_usage_error(
        &run(
            &with(&|v| v["categories"][2]["name"] = json!("purple")),
            &["--map", "purple=eggplant"],
        ),
        "category `purple` (--map purple=eggplant) has no box in any image",
    );
    assert_usage_error(
        &run(&json!({"images": 3}), &[]),
        "bad.json: not COCO labels:",
    );
    // A category mapped to `ignore` is left out: its boxes are no sample.
    let path = write(
        &dir.join("ignore.json"),
        &with(&|v| v["categories"][2]["name"] = json!("leaf")),
    );
    let ok = dir.join("ok.toml");
    assert_success(&calibrate(
        &dir,
        path.as_ref(),
        &ok,
        &["--map", "leaf=ignore"],
    ));
    assert!(ok.exists());
    // A missing labels file is the system's error (exit 1), naming it.
    let out = calibrate(&dir, &dir.join("none.json"), &toml, &[]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("none.json"));
}
