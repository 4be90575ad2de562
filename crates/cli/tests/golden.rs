//! Every command's output, byte for byte, against the outputs of the version before the request
//! layer (commit 1ee3e8f): the JSON reports, the text reports, the rendered images, the trace,
//! the plot, the recording (MCAP) and the results file. Outputs that hold wall-clock times
//! (`plan` and `mission` text) are pinned elsewhere.
//!
//! `tests/fixtures/golden/cli.toml` holds each output's size and FNV-1a hash. When a change of
//! output is intended, `FRUITCOUNT_BLESS=1 cargo test -p fruitcount-cli --test golden` rewrites
//! it; the diff of that file then shows which outputs changed. `FRUITCOUNT_GOLDEN_BIN` runs
//! another binary instead (the pinned values were written so, by the binary of 1ee3e8f; then
//! `eval.json` alone was re-pinned when results lines began to be read back exactly, serde_json's
//! `float_roundtrip`: its `mean_time_s` of 162.32375 became 162.32375000000002, the exact mean).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;
use common::*;
use std::collections::BTreeMap;

/// FNV-1a, 64 bits: stable across Rust versions and platforms, unlike `DefaultHasher`.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

fn golden_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/fixtures/golden/cli.toml")
}

/// The binary under test (or another version's, to pin its outputs).
fn run(args: &[&str]) -> Output {
    let bin = std::env::var_os("FRUITCOUNT_GOLDEN_BIN").map_or_else(
        || PathBuf::from(env!("CARGO_BIN_EXE_fruitcount")),
        PathBuf::from,
    );
    Command::new(bin).args(args).output().unwrap()
}

/// Runs the commands in `dir`; every output's bytes by name.
fn outputs(dir: &std::path::Path) -> BTreeMap<String, Vec<u8>> {
    let g = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/fixtures/gazebo_frames");
    let (tomato_rgb, tomato_depth) = (g.join("tomato_color.png"), g.join("tomato_depth.png"));
    let p = |name: &str| dir.join(name).to_str().unwrap().to_string();
    let commands: Vec<(&str, Vec<String>)> = vec![
        (
            "mission_random.json",
            vec![
                "mission".into(),
                "Tomato".into(),
                "2".into(),
                "--json".into(),
            ],
        ),
        (
            "mission_eval4.json",
            [
                "mission",
                "Tomato",
                "2",
                "3",
                "--scenario",
                "eval_4",
                "--json",
                "--trace",
            ]
            .iter()
            .map(|s| s.to_string())
            .chain([
                p("trace.csv"),
                "--plot".into(),
                p("plot.png"),
                "--record".into(),
                p("m.mcap"),
            ])
            .collect(),
        ),
        (
            "mission_disturbed.json",
            [
                "mission",
                "Pepper",
                "21",
                "--seed",
                "3",
                "--wind",
                "4",
                "--odometry-noise",
                "0.01",
                "--strategy",
                "paper",
                "--json",
            ]
            .iter()
            .map(|s| s.to_string())
            .collect(),
        ),
        (
            "plan.json",
            ["plan", "Tomato", "2", "3", "8", "--json", "--csv"]
                .iter()
                .map(|s| s.to_string())
                .chain([p("plan.csv"), "--svg".into(), p("plan.svg")])
                .collect(),
        ),
        (
            "render.txt",
            [
                "render",
                "--bed",
                "14",
                "--side",
                "west",
                "--scenario",
                "eval_4",
                "--rgb",
            ]
            .iter()
            .map(|s| s.to_string())
            .chain([
                p("a.png"),
                "--depth".into(),
                p("a.npy"),
                "--truth".into(),
                p("a.json"),
            ])
            .collect(),
        ),
        (
            "count.json",
            vec![
                "count".into(),
                "--rgb".into(),
                p("a.png"),
                "--depth".into(),
                p("a.npy"),
                "--json".into(),
            ],
        ),
        (
            "count.txt",
            vec![
                "count".into(),
                "--rgb".into(),
                tomato_rgb.to_str().unwrap().into(),
                "--depth".into(),
                tomato_depth.to_str().unwrap().into(),
            ],
        ),
        (
            "replay.json",
            vec!["replay".into(), p("m.mcap"), "--json".into()],
        ),
        ("replay.txt", vec!["replay".into(), p("m.mcap")]),
        (
            "eval.json",
            vec![
                "eval".into(),
                "--missions".into(),
                "2".into(),
                "--seed".into(),
                "1".into(),
                "--out".into(),
                p("e.jsonl"),
                "--json".into(),
            ],
        ),
        (
            "summarize.txt",
            vec!["eval".into(), "--summarize".into(), p("e.jsonl")],
        ),
    ];
    let mut out = BTreeMap::new();
    for (name, args) in commands {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = run(&args);
        assert_success(&o);
        // The rendered frame's stdout names the files: written relative to the test's folder.
        let stdout = String::from_utf8_lossy(&o.stdout).replace(dir.to_str().unwrap(), "DIR");
        out.insert(name.to_string(), stdout.into_bytes());
    }
    for f in [
        "trace.csv",
        "plot.png",
        "m.mcap",
        "plan.csv",
        "plan.svg",
        "a.png",
        "a.npy",
        "a.json",
    ] {
        out.insert(f.to_string(), std::fs::read(dir.join(f)).unwrap());
    }
    // Results lines are appended in completion order.
    let text = std::fs::read_to_string(dir.join("e.jsonl")).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    lines.sort_unstable();
    out.insert("e.jsonl (sorted)".into(), lines.join("\n").into_bytes());
    out
}

#[test]
fn every_output_is_byte_for_byte_the_pinned_one() {
    let dir = tmp("golden");
    std::fs::create_dir_all(&dir).unwrap();
    let got = outputs(&dir);
    let mut table = toml::Table::new();
    for (name, bytes) in &got {
        let mut entry = toml::Table::new();
        entry.insert("bytes".into(), toml::Value::Integer(bytes.len() as i64));
        entry.insert(
            "fnv1a".into(),
            toml::Value::String(format!("{:016x}", fnv1a(bytes))),
        );
        table.insert(name.clone(), toml::Value::Table(entry));
    }
    if std::env::var_os("FRUITCOUNT_BLESS").is_some() {
        let text = format!(
            "# Written by FRUITCOUNT_BLESS=1 cargo test -p fruitcount-cli --test golden; see that test.\n{}",
            toml::to_string(&table).unwrap()
        );
        std::fs::write(golden_path(), text).unwrap();
        return;
    }
    let text = std::fs::read_to_string(golden_path()).unwrap();
    let want: toml::Table = toml::from_str(&text).unwrap();
    let differ: Vec<String> = want
        .keys()
        .chain(table.keys())
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .filter(|k| want.get(*k) != table.get(*k))
        .map(|k| format!("{k}: pinned {:?}, now {:?}", want.get(k), table.get(k)))
        .collect();
    assert!(differ.is_empty(), "outputs changed:\n{}", differ.join("\n"));
}
