//! `fruitcount eval`: the tables, the results file, resuming, figures and bad inputs.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;
use common::*;
use std::collections::BTreeSet;

fn lines(path: &std::path::Path) -> BTreeSet<String> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(str::to_string)
        .collect()
}

#[test]
fn an_interrupted_run_resumed_gives_the_same_file_as_one_run() {
    let seed = quick_seed(4).to_string();
    let (whole, parts) = (tmp("whole.jsonl"), tmp("parts.jsonl"));
    let _ = std::fs::remove_file(&whole);
    let _ = std::fs::remove_file(&parts);
    let run = |n: &str, out: &std::path::Path| {
        let out = fruitcount(&[
            "eval",
            "--missions",
            n,
            "--seed",
            &seed,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_success(&out);
        String::from_utf8(out.stdout).unwrap()
    };
    let text = run("4", &whole);
    // Interrupted after 2 (a run of 2 is exactly what a kill after 2 leaves), then resumed.
    run("2", &parts);
    assert_eq!(lines(&parts).len(), 2);
    let resumed = run("4", &parts);
    assert_eq!(lines(&parts), lines(&whole));
    assert_eq!(lines(&whole).len(), 4);
    // Resuming again flies nothing and duplicates nothing.
    run("4", &parts);
    assert_eq!(std::fs::read_to_string(&parts).unwrap().lines().count(), 4);
    // The tables are the same whichever way the file was made.
    let tables = |t: &str| t.lines().take(12).collect::<Vec<_>>().join("\n");
    assert_eq!(tables(&text), tables(&resumed));
    assert!(
        text.starts_with("Table 1: mean score over 4 missions\n"),
        "{text}"
    );
    assert!(text.contains("Table 2: missions with problems"), "{text}");
    // --summarize prints the same tables from the file.
    let out = fruitcount(&["eval", "--summarize", whole.to_str().unwrap()]);
    assert_success(&out);
    assert_eq!(
        tables(&String::from_utf8(out.stdout).unwrap()),
        tables(&text)
    );
    // Two files side by side: the same missions, so equal on all 4.
    let out = fruitcount(&[
        "eval",
        "--summarize",
        whole.to_str().unwrap(),
        parts.to_str().unwrap(),
    ]);
    assert_success(&out);
    let cmp = String::from_utf8(out.stdout).unwrap();
    assert!(
        cmp.contains(
            "4 common missions, better on 0, equal on 4, worse on 0; ratio of means 1.000"
        ),
        "{cmp}"
    );
    let out = fruitcount(&[
        "eval",
        "--summarize",
        whole.to_str().unwrap(),
        parts.to_str().unwrap(),
        "--plots",
        tmp("cmp-plots").to_str().unwrap(),
    ]);
    assert_usage_error(&out, "--plots draws one results file");
    // Every line is a mission report plus index, eval_seed and strategy.
    for l in lines(&whole) {
        let v: serde_json::Value = serde_json::from_str(&l).unwrap();
        for key in [
            "index",
            "eval_seed",
            "strategy",
            "plant",
            "beds",
            "count",
            "truth",
            "points",
        ] {
            assert!(v.get(key).is_some(), "{key} missing in {l}");
        }
        assert_eq!(v["count"], v["truth"]);
        assert_eq!(v["collisions"], 0);
    }
}

#[test]
fn json_summary_and_figures() {
    let seed = quick_seed(2).to_string();
    let dir = tmp("plots");
    let out = fruitcount(&[
        "eval",
        "--missions",
        "2",
        "--seed",
        &seed,
        "--strategy",
        "paper",
        "--json",
        "--plots",
        dir.to_str().unwrap(),
    ]);
    assert_success(&out);
    let s: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(s["missions"], 2);
    for k in ["fruit", "time", "distance", "collision", "total"] {
        assert!(s["mean"][k].is_number(), "{s}");
    }
    for k in [
        "missing_beds",
        "with_collisions",
        "counting_errors",
        "voided",
    ] {
        assert_eq!(s[k]["missions"], 0, "{s}");
    }
    for f in [
        "beds.png",
        "lengths.png",
        "species.png",
        "scores.png",
        "terms_vs_beds.png",
    ] {
        let bytes = std::fs::read(dir.join(f)).unwrap();
        assert_eq!(&bytes[..4], b"\x89PNG", "{f}");
    }
}

#[test]
fn bad_inputs_are_clear_and_never_touch_the_results_file() {
    assert_usage_error(
        &fruitcount(&["eval", "--missions", "0"]),
        "the number of missions must be at least 1",
    );
    assert_usage_error(
        &fruitcount(&["eval", "--missions", "1", "--strategy", "fast"]),
        "unknown strategy `fast`",
    );
    assert_usage_error(
        &fruitcount(&["eval", "--missions", "1", "--jobs", "0"]),
        "the number of threads must be at least 1",
    );
    assert_clap_error(
        &fruitcount(&["eval", "--missions", "1", "--seed", "-1"]),
        "-1",
    );
    assert_clap_error(&fruitcount(&["eval"]), "--missions");
    // A results file holding garbage: refused, left as it was.
    let garbage = tmp("garbage.jsonl");
    std::fs::write(&garbage, "hello\nworld\n").unwrap();
    let out = fruitcount(&[
        "eval",
        "--missions",
        "1",
        "--out",
        garbage.to_str().unwrap(),
    ]);
    assert_usage_error(&out, "line 1 is not a mission record");
    assert_eq!(std::fs::read_to_string(&garbage).unwrap(), "hello\nworld\n");
    // Another seed's missions: refused, left as they were.
    let seed = quick_seed(1);
    let mine = tmp("seed.jsonl");
    let _ = std::fs::remove_file(&mine);
    let s = seed.to_string();
    assert_success(&fruitcount(&[
        "eval",
        "--missions",
        "1",
        "--seed",
        &s,
        "--out",
        mine.to_str().unwrap(),
    ]));
    let before = std::fs::read_to_string(&mine).unwrap();
    let other = (seed + 1).to_string();
    let out = fruitcount(&[
        "eval",
        "--missions",
        "1",
        "--seed",
        &other,
        "--out",
        mine.to_str().unwrap(),
    ]);
    assert_usage_error(&out, &format!("holds missions of seed {seed}, not {other}"));
    let out = fruitcount(&[
        "eval",
        "--missions",
        "1",
        "--seed",
        &s,
        "--strategy",
        "paper",
        "--out",
        mine.to_str().unwrap(),
    ]);
    assert_usage_error(&out, "holds missions of strategy default, not paper");
    assert_eq!(std::fs::read_to_string(&mine).unwrap(), before);
    // An unwritable plot folder: refused before any mission is flown.
    let file = tmp("not-a-dir");
    std::fs::write(&file, "x").unwrap();
    let out = fruitcount(&[
        "eval",
        "--missions",
        "1",
        "--plots",
        file.join("sub").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.starts_with("error: cannot write into ") && err.lines().count() == 1,
        "{err}"
    );
    // --summarize of nothing.
    assert_usage_error(
        &fruitcount(&["eval", "--summarize", tmp("absent.jsonl").to_str().unwrap()]),
        "no such results file",
    );
    assert_usage_error(
        &fruitcount(&["eval", "--summarize", garbage.to_str().unwrap()]),
        "line 1",
    );
}

#[test]
fn a_record_is_replayed_by_fruitcount_mission() {
    let seed = quick_seed(1).to_string();
    let out = tmp("replay.jsonl");
    let _ = std::fs::remove_file(&out);
    for strategy in ["default", "paper"] {
        let _ = std::fs::remove_file(&out);
        let run = fruitcount(&[
            "eval",
            "--missions",
            "1",
            "--seed",
            &seed,
            "--strategy",
            strategy,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_success(&run);
        let text = std::fs::read_to_string(&out).unwrap();
        let record: serde_json::Value = serde_json::from_str(text.trim()).unwrap();
        let mut args = vec![
            "mission".to_string(),
            record["plant"].as_str().unwrap().to_string(),
        ];
        args.extend(
            record["beds"]
                .as_array()
                .unwrap()
                .iter()
                .map(|b| b.to_string()),
        );
        args.extend([
            "--seed".to_string(),
            record["seed"].to_string(),
            "--strategy".to_string(),
            strategy.to_string(),
            "--json".to_string(),
        ]);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let m = fruitcount(&args);
        assert_success(&m);
        let report: serde_json::Value = serde_json::from_slice(&m.stdout).unwrap();
        // Every field of the mission's report is the record's.
        for (k, v) in report.as_object().unwrap() {
            assert_eq!(&record[k], v, "{strategy}: field {k}");
        }
    }
    assert_usage_error(
        &fruitcount(&["mission", "Tomato", "2", "--strategy", "fast"]),
        "unknown strategy `fast`",
    );
}

#[test]
fn settings_from_set_and_a_file_agree_and_bad_ones_are_refused() {
    let file = tmp("fast.toml");
    std::fs::write(&file, "pass_speed = 0.6\n").unwrap();
    let a = fruitcount(&[
        "eval",
        "--missions",
        "1",
        "--seed",
        "2",
        "--set",
        "pass_speed=0.6",
        "--json",
    ]);
    let b = fruitcount(&[
        "eval",
        "--missions",
        "1",
        "--seed",
        "2",
        "--settings",
        file.to_str().unwrap(),
        "--json",
    ]);
    assert_success(&a);
    assert_eq!(a.stdout, b.stdout);
    let out = tmp("fast.jsonl");
    let _ = std::fs::remove_file(&out);
    assert_success(&fruitcount(&[
        "eval",
        "--missions",
        "1",
        "--seed",
        "2",
        "--set",
        "pass_speed=0.6",
        "--out",
        out.to_str().unwrap(),
    ]));
    let line = std::fs::read_to_string(&out).unwrap();
    assert!(line.contains("\"settings\":{"), "{line}");
    // The same file with other settings is refused, and left as it was.
    assert_usage_error(
        &fruitcount(&[
            "eval",
            "--missions",
            "1",
            "--seed",
            "2",
            "--out",
            out.to_str().unwrap(),
        ]),
        "holds missions of settings",
    );
    assert_eq!(std::fs::read_to_string(&out).unwrap(), line);
    assert_usage_error(
        &fruitcount(&["eval", "--missions", "1", "--set", "pass_sped=1"]),
        "settings: unknown field `pass_sped`",
    );
    std::fs::write(&file, "pass_speed = 0.6\nstandof = 2\n").unwrap();
    assert_usage_error(
        &fruitcount(&[
            "eval",
            "--missions",
            "1",
            "--settings",
            file.to_str().unwrap(),
        ]),
        "fast.toml: line 2: unknown field `standof`",
    );
}
