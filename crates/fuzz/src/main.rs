//! `fruitcount-fuzz [--seconds N | --inputs N] [--target NAME]… [--seed S]`: runs each target
//! on its corpus and on mutations of it, and reports the findings (exit 1 if any).
//! `fruitcount-fuzz --make-corpus` writes the seed corpus from the project's own writers and
//! data files. `scripts/fuzz --seconds N` runs it in release mode.

use fruitcount_fuzz::{Budget, alloc, corpus_dir, run, targets};
use std::path::Path;
use std::process::ExitCode;
use std::time::Duration;

#[global_allocator]
static ALLOC: alloc::Counting = alloc::Counting;

fn usage(message: &str) -> ExitCode {
    eprintln!("error: {message}");
    eprintln!(
        "usage: fruitcount-fuzz [--seconds N | --inputs N] [--target NAME]... [--seed S] | --make-corpus"
    );
    ExitCode::from(2)
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut budget = Budget::Time(Duration::from_secs(10));
    let mut only: Vec<String> = Vec::new();
    let mut seed = 0u64;
    let mut i = 0;
    while i < args.len() {
        let value = |i: usize| args.get(i + 1).cloned().unwrap_or_default();
        match args[i].as_str() {
            "--make-corpus" => return make_corpus(),
            "--seconds" => match value(i).parse::<f64>() {
                Ok(s) if s.is_finite() && s >= 0.0 => {
                    budget = Budget::Time(Duration::from_secs_f64(s));
                }
                _ => return usage(&format!("--seconds `{}` is not a number ≥ 0", value(i))),
            },
            "--inputs" => match value(i).parse::<u64>() {
                Ok(n) => budget = Budget::Inputs(n),
                _ => return usage(&format!("--inputs `{}` is not a count", value(i))),
            },
            "--seed" => match value(i).parse::<u64>() {
                Ok(s) => seed = s,
                _ => return usage(&format!("--seed `{}` is not a number", value(i))),
            },
            "--target" => only.push(value(i)),
            other => return usage(&format!("unknown argument `{other}`")),
        }
        i += 2;
    }
    let all = targets::all();
    for name in &only {
        if !all.iter().any(|t| t.name == name) {
            let names: Vec<&str> = all.iter().map(|t| t.name).collect();
            return usage(&format!(
                "unknown target `{name}` (known: {})",
                names.join(", ")
            ));
        }
    }
    fruitcount_fuzz::install();
    let mut failed = false;
    println!("target            inputs   inputs/s  findings");
    for t in all
        .iter()
        .filter(|t| only.is_empty() || only.iter().any(|n| n == t.name))
    {
        match run(t, budget, seed) {
            Ok(r) => {
                println!(
                    "{:<16} {:>8} {:>10.0}  {}",
                    t.name,
                    r.inputs,
                    r.inputs as f64 / r.seconds.max(1e-9),
                    r.findings.len()
                );
                for (f, path) in r.findings.iter().take(5) {
                    println!("  {f}: {}", path.display());
                }
                failed |= !r.findings.is_empty();
            }
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
        }
    }
    if failed {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}

fn write(target: &str, name: &str, bytes: &[u8]) -> Result<(), String> {
    let dir = corpus_dir().join(target);
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    std::fs::write(dir.join(name), bytes).map_err(|e| format!("{name}: {e}"))
}

fn copy(target: &str, from: &str) -> Result<(), String> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(from);
    let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    write(target, &name, &bytes)
}

fn make_corpus() -> ExitCode {
    match corpus_files() {
        Ok(()) => {
            println!("corpus written to {}", corpus_dir().display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}

/// The offsets of the header's profile-string length and of the first chunk's
/// compression-name length in an MCAP file whose second record is a chunk.
fn mcap_lengths(bytes: &[u8]) -> Result<(usize, usize), String> {
    const MAGIC: usize = 8;
    let u64_at = |at: usize| -> Result<usize, String> {
        let b: [u8; 8] = bytes
            .get(at..at + 8)
            .and_then(|s| s.try_into().ok())
            .ok_or("a short MCAP file")?;
        usize::try_from(u64::from_le_bytes(b)).map_err(|x| x.to_string())
    };
    if bytes.get(MAGIC) != Some(&0x01) {
        return Err("the first MCAP record is not a header".into());
    }
    let chunk = MAGIC + 9 + u64_at(MAGIC + 1)?;
    if bytes.get(chunk) != Some(&0x06) {
        return Err("the second MCAP record is not a chunk".into());
    }
    // Chunk: opcode, length, start time, end time, uncompressed size, CRC, compression.
    Ok((MAGIC + 9, chunk + 9 + 8 + 8 + 8 + 4))
}

/// Where the record after the chunk whose compression-name length is at `at` starts.
fn chunk_end(bytes: &[u8], at: usize) -> Result<usize, String> {
    let start = at - (9 + 8 + 8 + 8 + 4);
    let b: [u8; 8] = bytes
        .get(start + 1..start + 9)
        .and_then(|s| s.try_into().ok())
        .ok_or("a short MCAP file")?;
    let len = usize::try_from(u64::from_le_bytes(b)).map_err(|x| x.to_string())?;
    Ok(start + 9 + len)
}

/// A small RGB-D frame of the renderer's format, with a red disc on green.
fn tiny_frame(w: usize, h: usize) -> fruitcount_sim::Frame {
    let mut rgb = Vec::with_capacity(w * h * 3);
    let mut depth = Vec::with_capacity(w * h);
    for v in 0..h {
        for u in 0..w {
            let (du, dv) = (u as f64 - w as f64 / 2.0, v as f64 - h as f64 / 2.0);
            let fruit = du * du + dv * dv < (h as f64 / 4.0).powi(2);
            rgb.extend_from_slice(if fruit {
                &[200, 20, 20]
            } else {
                &[40, 120, 40]
            });
            depth.push(if fruit { 2.9 } else { 3.0 });
        }
    }
    fruitcount_sim::Frame {
        width: w,
        height: h,
        rgb,
        depth,
        ids: vec![0; w * h],
        world_from_camera: nalgebra::Isometry3::identity(),
    }
}

fn corpus_files() -> Result<(), String> {
    use fruitcount_ros::Cdr;
    use fruitcount_ros::msg::CompressedImage;
    let e = |x: fruitcount::Error| x.to_string();
    copy("faults_toml", "data/faults/field.toml")?;
    write(
        "faults_toml",
        "one.toml",
        b"[odometry_freeze]\nrate = 0.5\nduration_s = 2.0\n",
    )?;
    let mut s = fruitcount::settings::Settings::default();
    for (k, v) in [
        ("pass_speed", "0.5"),
        ("dwell", "0.5"),
        ("detector.fruit_min_area_px", "80"),
        ("camera.exposure_gain", "0.8"),
        ("faults.frame_drop", "0.02"),
    ] {
        s.set(k, v).map_err(e)?;
    }
    write(
        "settings_toml",
        "settings.toml",
        s.to_toml().map_err(e)?.as_bytes(),
    )?;
    copy("scenario_toml", "data/scenarios/eval_4.toml")?;
    copy("scenario_toml", "data/scenarios/eval_1.toml")?;
    copy("camera_toml", "data/cameras/harsh.toml")?;
    copy("camera_toml", "data/cameras/realsense_d435.toml")?;
    copy("detector_toml", "data/detector.toml")?;
    copy("coco_json", "crates/fuzz/seeds/labels.json")?;
    copy("results_jsonl", "crates/fuzz/seeds/results.jsonl")?;

    let dir = std::env::temp_dir().join(format!("fruitcount-corpus-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|x| x.to_string())?;
    let frame = tiny_frame(16, 12);
    let npy = dir.join("d.npy");
    fruitcount::io::write_npy_f32(&npy, &frame.depth, 12, 16).map_err(e)?;
    write(
        "npy_depth",
        "depth.npy",
        &std::fs::read(&npy).map_err(|x| x.to_string())?,
    )?;
    let png = dir.join("c.png");
    fruitcount::io::write_png_rgb(&png, &frame.rgb, 16, 12).map_err(e)?;
    let png_bytes = std::fs::read(&png).map_err(|x| x.to_string())?;
    write("png_rgb", "color.png", &png_bytes)?;
    copy("png_depth", "tests/fixtures/gazebo_frames/tomato_depth.png")?;
    let mut jpeg = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 90)
        .encode(&frame.rgb, 16, 12, image::ExtendedColorType::Rgb8)
        .map_err(|x| x.to_string())?;
    write("jpeg_rgb", "color.jpg", &jpeg)?;

    // A bag of two frames: colour, depth, camera info, odometry.
    let (rgb, depth) = fruitcount::recording::image_msgs(&frame, 1_000_000);
    let k = fruitcount_sim::Camera::default().intrinsics;
    let info = fruitcount::recording::camera_info(&k, 1_000_000);
    let state = fruitcount_sim::UavState {
        t_s: 0.001,
        position: nalgebra::Point3::new(1.0, 2.0, 2.0),
        velocity: Default::default(),
        attitude: Default::default(),
        angular_velocity_body: Default::default(),
    };
    let odom = fruitcount::recording::odometry_msg(&state);
    let two_frames = |info: &fruitcount_ros::msg::CameraInfo| -> Result<Vec<u8>, String> {
        let mut bag = fruitcount_ros::BagWriter::new(std::io::Cursor::new(Vec::new()))
            .map_err(|x| x.to_string())?;
        let t_rgb = bag
            .topic("/red/camera/color/image_raw")
            .map_err(|x| x.to_string())?;
        let t_depth = bag
            .topic("/red/camera/depth/image_raw")
            .map_err(|x| x.to_string())?;
        let t_info = bag
            .topic("/red/camera/color/camera_info")
            .map_err(|x| x.to_string())?;
        let t_odom = bag.topic("/red/odometry").map_err(|x| x.to_string())?;
        for k in 0..2u64 {
            let ns = 1_000_000 + k * 100_000_000;
            bag.write(&t_odom, ns, &odom).map_err(|x| x.to_string())?;
            bag.write(&t_info, ns, info).map_err(|x| x.to_string())?;
            bag.write(&t_rgb, ns, &rgb).map_err(|x| x.to_string())?;
            bag.write(&t_depth, ns, &depth).map_err(|x| x.to_string())?;
        }
        Ok(bag.finish().map_err(|x| x.to_string())?.into_inner())
    };
    let bytes = two_frames(&info)?;
    write("mcap", "two_frames.mcap", &bytes)?;
    // The camera info of a finding: a focal length of 6e233 pixels scaled a window to
    // usize::MAX.
    let mut far = info.clone();
    far.k[0] = 5.920_714_047_159_83e233;
    write(
        "mcap",
        "regression_camera_info_focal_length.mcap",
        &two_frames(&far)?,
    )?;
    // Two regression seeds (fuzzing found their like): the header's profile string and the
    // first chunk's compression name declare lengths of gigabytes.
    let (header, chunk) = mcap_lengths(&bytes)?;
    let mut lying = bytes.clone();
    lying[header..header + 4].copy_from_slice(&2_974_174_493u32.to_le_bytes());
    write("mcap", "regression_header_string_length.mcap", &lying)?;
    let mut lying = bytes.clone();
    lying[chunk..chunk + 4].copy_from_slice(&2_147_483_392u32.to_le_bytes());
    write("mcap", "regression_chunk_compression_length.mcap", &lying)?;
    // And a record after the chunk declaring 488 MB in a 4.5 KB file (the reader reserved it).
    let after = chunk_end(&bytes, chunk)?;
    let mut lying = bytes.clone();
    lying[after + 1..after + 9].copy_from_slice(&488_243_200u64.to_le_bytes());
    write("mcap", "regression_record_beyond_end.mcap", &lying)?;

    let cdr = |tag: u8, f: &dyn Fn(&mut fruitcount_ros::CdrWriter)| {
        let mut w = fruitcount_ros::CdrWriter::new();
        f(&mut w);
        let mut v = vec![tag];
        v.extend(w.into_bytes());
        v
    };
    write("cdr", "image.bin", &cdr(0, &|w| rgb.write(w)))?;
    let compressed = CompressedImage {
        header: rgb.header.clone(),
        format: "png".into(),
        data: fruitcount_ros::msg::Bytes(png_bytes.clone()),
    };
    write("cdr", "compressed.bin", &cdr(1, &|w| compressed.write(w)))?;
    write("cdr", "camera_info.bin", &cdr(2, &|w| info.write(w)))?;
    write("cdr", "odometry.bin", &cdr(3, &|w| odom.write(w)))?;
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}
