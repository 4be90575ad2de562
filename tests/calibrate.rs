//! Calibration from labelled photos (issue 14): rendered frames whose colours were shifted far
//! outside the default ranges (hue +10, saturation ×0.7), labelled by COCO files written from
//! the renderer's truth (`render --coco`), calibrate a detector on three of them that counts
//! the others exactly, where the defaults do not.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use fruitcount::count::ParamsSource;
use fruitcount::request::CalibrateRequest;
use fruitcount::request::coco_json;
use fruitcount::robustness::every_view;
use fruitcount::sim::camera::ViewParams;
use fruitcount::sim::{CameraProfile, Motion, PlantConfig, RenderOptions, Species, World};
use fruitcount::view::{View, ViewPose, render_view};
use fruitcount::vision::{Detector, Frame, Fruit, RgbView};

/// OpenCV hue units (half degrees) and the saturation factor of the shift.
const HUE_SHIFT: f64 = 10.0;
const SATURATION: f64 = 0.7;

/// `rgb` with every pixel's hue turned by `hue` OpenCV units and its saturation scaled.
fn shifted(rgb: &[u8], hue: f64, sat: f64) -> Vec<u8> {
    let mut out = Vec::with_capacity(rgb.len());
    for px in rgb.chunks_exact(3) {
        let [r, g, b] = [px[0], px[1], px[2]].map(|v| f64::from(v) / 255.0);
        let (max, min) = (r.max(g).max(b), r.min(g).min(b));
        let d = max - min;
        let h6 = if d == 0.0 {
            0.0
        } else if max == r {
            ((g - b) / d).rem_euclid(6.0)
        } else if max == g {
            (b - r) / d + 2.0
        } else {
            (r - g) / d + 4.0
        };
        let s = if max > 0.0 { d / max * sat } else { 0.0 };
        let h6 = (h6 + hue / 30.0).rem_euclid(6.0);
        let (v, c) = (max, max * s);
        let x = c * (1.0 - ((h6 % 2.0) - 1.0).abs());
        let (r1, g1, b1) = match h6 as u32 {
            0 => (c, x, 0.0),
            1 => (x, c, 0.0),
            2 => (0.0, c, x),
            3 => (0.0, x, c),
            4 => (x, 0.0, c),
            _ => (c, 0.0, x),
        };
        let m = v - c;
        out.extend([r1, g1, b1].map(|k| ((k + m) * 255.0).round().clamp(0.0, 255.0) as u8));
    }
    out
}

fn fruit_of(s: Species) -> Fruit {
    Fruit::ALL[s.index()]
}

/// The COCO labels of `v` as `render --coco` writes them: the fruit the truth rule says must
/// be counted, and those it need not, as `iscrowd`.
fn labels(v: &View, file: &str) -> serde_json::Value {
    coco_json(v, file, Some(ViewParams::default().standoff_m), 1.0)
}

/// Merges single-image COCO files into one, renumbering the images.
fn merge(files: &[serde_json::Value]) -> serde_json::Value {
    let mut images = Vec::new();
    let mut annotations = Vec::new();
    for (i, f) in files.iter().enumerate() {
        let mut im = f["images"][0].clone();
        im["id"] = (i + 1).into();
        images.push(im);
        for a in f["annotations"].as_array().unwrap() {
            let mut a = a.clone();
            a["image_id"] = (i + 1).into();
            a["id"] = (annotations.len() + 1).into();
            annotations.push(a);
        }
    }
    serde_json::json!({
        "images": images,
        "categories": files[0]["categories"],
        "annotations": annotations,
    })
}

struct Shot {
    view: View,
    bed: u32,
}

/// Every 19th standard view of the seven scenarios (20 views, both sides, every row of beds).
fn views() -> Vec<Shot> {
    let worlds: Vec<World> = PlantConfig::builtin_names()
        .into_iter()
        .map(|n| World::scenario(n).unwrap())
        .collect();
    let profile = CameraProfile::default();
    let mut out = Vec::new();
    for (i, case) in every_view(&worlds).into_iter().step_by(19).enumerate() {
        let pose = ViewPose::Bed {
            bed: case.bed,
            side: case.side,
            view: ViewParams::default(),
        };
        let options = RenderOptions {
            seed: i as u64,
            ..RenderOptions::default()
        };
        let view = render_view(
            &worlds[case.world],
            &profile,
            &pose,
            &Motion::default(),
            &options,
        )
        .unwrap();
        out.push(Shot {
            view,
            bed: u32::from(case.bed.get()),
        });
    }
    out
}

/// The three views with the most sure labels that together show all three species.
fn training(shots: &[Shot]) -> Vec<usize> {
    let species = |i: usize| -> Vec<u64> {
        labels(&shots[i].view, "")["annotations"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|a| a["iscrowd"] == 0)
            .map(|a| a["category_id"].as_u64().unwrap())
            .collect()
    };
    let n = shots.len();
    let mut best = (0, vec![]);
    for a in 0..n {
        for b in a + 1..n {
            for c in b + 1..n {
                let all: Vec<u64> = [a, b, c].iter().flat_map(|&i| species(i)).collect();
                if (1..=3).all(|k| all.contains(&k)) && all.len() > best.0 {
                    best = (all.len(), vec![a, b, c]);
                }
            }
        }
    }
    best.1
}

/// Whether `d` counts `rgb` (of `shot`) within the truth rule's bounds; the misses are told.
fn exact(d: &Detector, shot: &Shot, rgb: &[u8], misses: &mut Vec<String>) -> bool {
    let f = &shot.view.frame;
    let frame = Frame::new(RgbView::new(f.width, f.height, rgb).unwrap(), None).unwrap();
    let got = d.count(&frame).unwrap();
    let standoff = ViewParams::default().standoff_m;
    let mut ok = true;
    for sp in Species::ALL {
        let (sure, maybe) = shot
            .view
            .truth
            .count_bounds(sp, standoff, (f.width, f.height), 1.0);
        let n = got.count(fruit_of(sp));
        if !(sure..=maybe).contains(&n) {
            ok = false;
            misses.push(format!("bed {} {sp:?}: {n} of {sure}..={maybe}", shot.bed));
        }
    }
    ok
}

/// Calibrates on the three training views shifted by `hue` (and the saturation factor), then
/// counts the other 17 shifted views.
fn calibrate_and_count(shots: &[Shot], hue: f64) {
    let dir =
        std::env::temp_dir().join(format!("fruitcount-calibrate-{}-{hue}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let rgbs: Vec<Vec<u8>> = shots
        .iter()
        .map(|s| shifted(&s.view.frame.rgb, hue, SATURATION))
        .collect();
    let train = training(shots);
    assert_eq!(train.len(), 3);
    let mut coco = Vec::new();
    for &i in &train {
        let (f, name) = (&shots[i].view.frame, format!("shot{i}.png"));
        fruitcount::io::write_png_rgb(&dir.join(&name), &rgbs[i], f.width, f.height).unwrap();
        coco.push(labels(&shots[i].view, &name));
    }
    let labels_path = dir.join("labels.json");
    std::fs::write(&labels_path, merge(&coco).to_string()).unwrap();
    let out = dir.join("detector.toml");
    let report = CalibrateRequest {
        images: dir.clone(),
        labels: labels_path,
        map: vec![],
        params: ParamsSource::Default,
        out: Some(out.clone()),
    }
    .validate()
    .unwrap()
    .run()
    .unwrap();
    let text = report.text();
    assert_eq!(report.mean_error, 0.0, "{text}");
    assert!(report.mean_error_before >= 2.0, "{text}");
    // The file written is the parameters found.
    let params = fruitcount::count::load_params(Some(&out)).unwrap();
    assert_eq!(params, report.params);
    let calibrated = Detector::new(params).unwrap();
    let default = Detector::default();
    let (mut held_out, mut ok, mut ok_before) = (0, 0, 0);
    let mut misses = Vec::new();
    for (i, shot) in shots.iter().enumerate().filter(|(i, _)| !train.contains(i)) {
        held_out += 1;
        ok += usize::from(exact(&calibrated, shot, &rgbs[i], &mut misses));
        ok_before += usize::from(exact(&default, shot, &rgbs[i], &mut Vec::new()));
    }
    eprintln!(
        "hue {hue:+}: {ok}/{held_out} held-out views exact calibrated, {ok_before} before\n{text}"
    );
    assert_eq!(ok, held_out, "hue {hue:+}: {misses:?}\n{text}");
    // The shift bites: the defaults count fewer than half of these views exactly.
    assert!(
        2 * ok_before < held_out,
        "hue {hue:+}: {ok_before} exact before"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn calibrating_on_three_shifted_frames_counts_the_other_shifted_frames_exactly() {
    let shots = views();
    assert_eq!(shots.len(), 20);
    for hue in [HUE_SHIFT, -HUE_SHIFT] {
        calibrate_and_count(&shots, hue);
    }
}
