//! The targets: every reader of the project, called as the command line calls it.

use crate::{Outcome, Target};
use fruitcount::replay::{ReplayOptions, replay};
use fruitcount_ros::{Cdr, CdrReader};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The name text readers are given, which their errors must carry.
pub const TEXT_NAME: &str = "fuzz.toml";

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

fn file(bytes: &[u8], dir: &Path, name: &str) -> Result<PathBuf, String> {
    let path = dir.join(name);
    std::fs::write(&path, bytes).map_err(|e| format!("scratch file: {e}"))?;
    Ok(path)
}

fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

fn library() -> &'static fruitcount_sim::PlantLibrary {
    static LIBRARY: OnceLock<fruitcount_sim::PlantLibrary> = OnceLock::new();
    LIBRARY.get_or_init(|| {
        fruitcount_sim::PlantLibrary::icuas24().unwrap_or_else(|e| {
            eprintln!("fuzz: the plant library does not load: {e}");
            std::process::exit(2)
        })
    })
}

fn faults_toml(b: &[u8], _: &Path) -> Outcome {
    fruitcount_sim::Faults::from_toml_str(&text(b), TEXT_NAME)
        .map(drop)
        .map_err(err)
}

fn settings_toml(b: &[u8], _: &Path) -> Outcome {
    fruitcount::settings::Settings::from_toml_str(&text(b), TEXT_NAME)
        .map(drop)
        .map_err(err)
}

fn scenario_toml(b: &[u8], _: &Path) -> Outcome {
    fruitcount_sim::PlantConfig::from_toml_str(&text(b), TEXT_NAME, library())
        .map(drop)
        .map_err(err)
}

fn camera_toml(b: &[u8], _: &Path) -> Outcome {
    fruitcount_sim::CameraProfile::from_toml_str(&text(b), TEXT_NAME)
        .map(drop)
        .map_err(err)
}

fn detector_toml(b: &[u8], _: &Path) -> Outcome {
    fruitcount_vision::Params::from_toml_str(&text(b))
        .map(drop)
        .map_err(err)
}

fn npy_depth(b: &[u8], dir: &Path) -> Outcome {
    let path = file(b, dir, "fuzz.npy")?;
    fruitcount::io::read_depth(&path).map(drop).map_err(err)
}

fn png_depth(b: &[u8], dir: &Path) -> Outcome {
    let path = file(b, dir, "fuzz.png")?;
    fruitcount::io::read_depth(&path).map(drop).map_err(err)
}

fn png_rgb(b: &[u8], dir: &Path) -> Outcome {
    let path = file(b, dir, "fuzz.png")?;
    fruitcount::io::read_rgb(&path).map(drop).map_err(err)
}

fn jpeg_rgb(b: &[u8], dir: &Path) -> Outcome {
    let path = file(b, dir, "fuzz.jpg")?;
    fruitcount::io::read_rgb(&path).map(drop).map_err(err)
}

fn mcap(b: &[u8], dir: &Path) -> Outcome {
    let path = file(b, dir, "fuzz.mcap")?;
    replay(&path, &ReplayOptions::default())
        .map(drop)
        .map_err(err)
}

/// The first byte picks the message type; the rest is its CDR payload.
fn cdr(b: &[u8], _: &Path) -> Outcome {
    use fruitcount_ros::msg::{CameraInfo, CompressedImage, Image, Odometry};
    let Some((&which, payload)) = b.split_first() else {
        return Ok(());
    };
    fn read<M: Cdr>(p: &[u8]) -> Outcome {
        let mut r = CdrReader::new(p).map_err(err)?;
        M::read(&mut r).map(drop).map_err(err)
    }
    match which % 4 {
        0 => read::<Image>(payload),
        1 => read::<CompressedImage>(payload),
        2 => read::<CameraInfo>(payload),
        _ => read::<Odometry>(payload),
    }
}

fn results_jsonl(b: &[u8], dir: &Path) -> Outcome {
    let path = file(b, dir, "fuzz.jsonl")?;
    fruitcount::eval::read_records(&path).map(drop).map_err(err)
}

fn coco_json(b: &[u8], _: &Path) -> Outcome {
    fruitcount::coco::Labels::from_json(&text(b))
        .map(drop)
        .map_err(err)
}

/// Every target.
pub fn all() -> Vec<Target> {
    vec![
        Target {
            name: "faults_toml",
            names_input: Some(TEXT_NAME),
            run: faults_toml,
        },
        Target {
            name: "settings_toml",
            names_input: Some(TEXT_NAME),
            run: settings_toml,
        },
        Target {
            name: "scenario_toml",
            names_input: Some(TEXT_NAME),
            run: scenario_toml,
        },
        Target {
            name: "camera_toml",
            names_input: Some(TEXT_NAME),
            run: camera_toml,
        },
        Target {
            name: "detector_toml",
            names_input: None,
            run: detector_toml,
        },
        Target {
            name: "npy_depth",
            names_input: Some("fuzz.npy"),
            run: npy_depth,
        },
        Target {
            name: "png_depth",
            names_input: Some("fuzz.png"),
            run: png_depth,
        },
        Target {
            name: "png_rgb",
            names_input: Some("fuzz.png"),
            run: png_rgb,
        },
        Target {
            name: "jpeg_rgb",
            names_input: Some("fuzz.jpg"),
            run: jpeg_rgb,
        },
        Target {
            name: "mcap",
            names_input: Some("fuzz.mcap"),
            run: mcap,
        },
        Target {
            name: "cdr",
            names_input: None,
            run: cdr,
        },
        Target {
            name: "results_jsonl",
            names_input: Some("fuzz.jsonl"),
            run: results_jsonl,
        },
        Target {
            name: "coco_json",
            names_input: None,
            run: coco_json,
        },
    ]
}
