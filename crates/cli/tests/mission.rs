//! `fruitcount mission`: the text report, JSON, the trace, the plot, determinism and bad
//! inputs.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;
use common::*;

fn json(args: &[&str]) -> serde_json::Value {
    let out = fruitcount(args);
    assert_success(&out);
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn the_main_command_reports_count_flight_and_score() {
    let out = fruitcount(&["mission", "Tomato", "2", "3", "8", "--scenario", "eval_4"]);
    assert_success(&out);
    let text = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<&str> = text.lines().collect();
    // eval_4: beds 2, 3, 8 hold 7, 4 and 0 tomatoes (scenario_bed_counts.csv).
    assert_eq!(
        lines[0], "mission Tomato 2 3 8 (scenario eval_4): counted 11 of 11 (exact)",
        "{text}"
    );
    assert_eq!(
        lines[1].split_whitespace().collect::<Vec<_>>()[..3],
        ["bed", "counted", "true"]
    );
    let bed2: Vec<&str> = lines[2].split_whitespace().collect();
    assert_eq!(bed2[..3], ["2", "7", "7"], "{text}");
    assert!(
        lines[5].starts_with("flight: ") && lines[5].contains(" m flown (planned "),
        "{text}"
    );
    // The ideal camera's exposure is an instant: the views are passed at up to the tracker's
    // limit, nearly level.
    assert!(
        lines[6].starts_with("views: 6 frames at up to ")
            && lines[6].contains("(cap 5.0 m/s: the tracker's limit), tilted at most "),
        "{text}"
    );
    assert_eq!(lines[7], "collisions: none");
    assert!(lines[8].starts_with("score: fruit 50.00 + time "), "{text}");
    assert!(
        lines[9].starts_with("best possible: ") && lines[9].contains(" through these views (≥ "),
        "{text}"
    );
    assert!(
        lines[10].starts_with("simulated in ") && lines[10].ends_with("real time)"),
        "{text}"
    );
}

#[test]
fn json_has_the_contract_fields_and_is_deterministic() {
    let args = [
        "mission", "Pepper", "21", "23", "--seed", "5", "--wind", "4", "--json",
    ];
    let a = json(&args);
    for key in [
        "plant",
        "beds",
        "count",
        "truth",
        "per_bed",
        "time_s",
        "distance_m",
        "collisions",
        "void",
        "points",
    ] {
        assert!(a.get(key).is_some(), "missing {key}: {a}");
    }
    for key in ["fruit", "time", "distance", "collision", "total"] {
        assert!(a["points"][key].is_number(), "points.{key}: {a}");
    }
    assert_eq!(a["plant"], "Pepper");
    assert_eq!(a["beds"], serde_json::json!([21, 23]));
    assert_eq!(a["world"], "organisers seed 5");
    assert_eq!(a["count"], a["truth"]);
    assert_eq!(a["collisions"], 0);
    assert!(a["void"].is_null());
    assert_eq!(a["per_bed"].as_array().unwrap().len(), 2);
    let per_bed_truth: u64 = a["per_bed"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b["truth"].as_u64().unwrap())
        .sum();
    assert_eq!(a["truth"].as_u64().unwrap(), per_bed_truth);
    // The score is the formula of DESIGN.md on the reported figures.
    let t = a["time_s"].as_f64().unwrap();
    let d = a["distance_m"].as_f64().unwrap();
    let p = &a["points"];
    assert!((p["time"].as_f64().unwrap() - 25.0 * (1.0 - t / 100.0).exp()).abs() < 1e-9);
    assert!(
        (p["distance"].as_f64().unwrap() - 25.0 * (2.0 * (1.0 - d / 150.0)).exp()).abs() < 1e-9
    );
    // Twice the same command, the same JSON (wind included: it is seeded).
    let b = json(&args);
    assert_eq!(a, b);
}

#[test]
fn a_scenario_flies_its_own_mission_without_words() {
    let a = json(&["mission", "--scenario", "eval_3", "--json"]);
    assert_eq!(a["plant"], "Pepper");
    assert_eq!(a["beds"], serde_json::json!([3, 8, 20, 21, 22, 23, 24, 27]));
    assert_eq!(a["count"], 45);
    assert_eq!(a["truth"], 45);
}

#[test]
fn trace_and_plot() {
    let (csv, png) = (tmp("m.csv"), tmp("m.png"));
    let out = fruitcount(&[
        "mission",
        "Eggplant",
        "5",
        "--trace",
        csv.to_str().unwrap(),
        "--plot",
        png.to_str().unwrap(),
        "--json",
    ]);
    assert_success(&out);
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t_s,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad,vx_m_s,vy_m_s,vz_m_s,ref_x_m,ref_y_m,ref_z_m,ref_yaw_rad"
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    // 50 Hz from 0 to the mission time; starts and ends at the start.
    assert_eq!(rows[0][0], 0.0);
    assert!((rows[1][0] - 0.02).abs() < 1e-9);
    let time_s = report["time_s"].as_f64().unwrap();
    assert!((rows.last().unwrap()[0] - time_s).abs() < 0.03);
    assert_eq!(rows[0][1..4], [1.5, 1.5, 2.0]);
    let last = rows.last().unwrap();
    let back = ((last[1] - 1.5).powi(2) + (last[2] - 1.5).powi(2) + (last[3] - 2.0).powi(2)).sqrt();
    assert!(back <= 0.2, "{back}");
    // The tracked reference stays within 0.15 m of the flown position.
    for r in &rows {
        let e = ((r[1] - r[10]).powi(2) + (r[2] - r[11]).powi(2) + (r[3] - r[12]).powi(2)).sqrt();
        assert!(e < 0.15, "{r:?}");
    }
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let img = image::load_from_memory(&bytes).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (1400, 860));
    // The flown path's orange is drawn.
    assert!(img.pixels().any(|p| p.0 == [230, 90, 20]));
}

#[test]
fn a_fly_through_mission_reports_its_stream_and_counts_exactly() {
    let out = fruitcount(&["mission", "--scenario", "eval_4", "--stream", "5"]);
    assert_success(&out);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("counted 42 of 42 (exact)"), "{text}");
    let line = text.lines().find(|l| l.starts_with("stream: ")).unwrap();
    assert!(
        line.contains(" frames at 5 Hz held a mission bed face, ")
            && line.ends_with("each bed fused in 3-D from all its frames"),
        "{line}"
    );
    let j = json(&["mission", "--scenario", "eval_4", "--stream", "5", "--json"]);
    let s = &j["stream"];
    assert_eq!(s["hz"], 5.0);
    let frames = s["frames"].as_u64().unwrap();
    assert!(frames > 20 && s["counted"].as_u64() == Some(frames), "{s}");
    assert!(s["per_face"][0].as_u64().unwrap() >= 1, "{s}");
    assert_eq!(j["count"], j["truth"]);
    // Without it, no stream in the report.
    assert!(
        json(&["mission", "--scenario", "eval_4", "--json"])
            .get("stream")
            .is_none()
    );
    // The stream's frames draw the camera's faults too: half of them dropped, and still exact.
    let j = json(&[
        "mission",
        "--scenario",
        "eval_4",
        "--stream",
        "5",
        "--fault",
        "frame_drop=0.5",
        "--json",
    ]);
    let s = &j["stream"];
    let missing = s["problems"]["missing"].as_u64().unwrap();
    assert!(
        missing > 0 && s["counted"].as_u64().unwrap() + missing == s["frames"].as_u64().unwrap(),
        "{s}"
    );
    assert_eq!(j["count"], j["truth"]);
}

#[test]
fn bad_missions_are_one_line_errors() {
    for (args, needle) in [
        (&["mission"][..], "no mission"),
        (&["mission", "Tomato"][..], "no beds"),
        (&["mission", "Apple", "1", "2"][..], "unknown plant `Apple`"),
        (
            &["mission", "Tomato", "0", "28"][..],
            "bed 0 does not exist",
        ),
        (
            &["mission", "Tomato", "2", "two"][..],
            "bed `two` is not a number",
        ),
        (
            &["mission", "Tomato", "2", "2"][..],
            "bed 2 is listed twice",
        ),
        (
            &["mission", "Tomato", "2", "--scenario", "nope"][..],
            "unknown scenario `nope`",
        ),
        (
            &["mission", "Tomato", "2", "--wind", "-1"][..],
            "the wind must be a finite value ≥ 0, not -1",
        ),
        (
            &["mission", "--scenario", "eval_4", "--odometry-noise", "nan"][..],
            "the odometry noise must be a finite value ≥ 0, not NaN",
        ),
        (
            &["mission", "--scenario", "eval_4", "--procedural"][..],
            "procedural plants replace a scenario's",
        ),
        (
            &["mission", "--scenario", "eval_4", "--stream", "60"][..],
            "the stream's rate must be a rate in Hz from 0 (off) to the 50 Hz control rate, not 60",
        ),
        (
            &["mission", "--scenario", "eval_4", "--stream", "-1"][..],
            "not -1",
        ),
        (
            &["mission", "--scenario", "eval_4", "--stream", "nan"][..],
            "not NaN",
        ),
    ] {
        assert_usage_error(&fruitcount(args), needle);
    }
    // The stack's counter already counts every frame it is sent: no stream of its own.
    let out = fruitcount(&["mission", "--ros2", "--stream", "10"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot be used with"));
    let bad = tmp("bad_scenario.toml");
    std::fs::write(
        &bad,
        "name = \"x\"\n[[plant]]\nmodel = \"tomato_1\"\nbed = 30\nslot = 0\nyaw = 0\n",
    )
    .unwrap();
    let out = fruitcount(&[
        "mission",
        "Tomato",
        "2",
        "--scenario",
        bad.to_str().unwrap(),
    ]);
    assert_usage_error(&out, "bad_scenario.toml");
    std::fs::write(&bad, "this is = = not toml").unwrap();
    let out = fruitcount(&[
        "mission",
        "Tomato",
        "2",
        "--scenario",
        bad.to_str().unwrap(),
    ]);
    assert_usage_error(&out, "line 1, column");
}

#[test]
fn the_readme_first_command_counts_fruit_in_a_world_like_the_organisers() {
    // The README's first command: the default world is made for the mission, as the
    // organisers' generator made theirs, so its beds carry the mission's species.
    let a = json(&["mission", "Tomato", "2", "3", "8", "--json"]);
    assert_eq!(a["world"], "organisers seed 0");
    assert!(a["truth"].as_u64().unwrap() > 0, "{a}");
    assert_eq!(a["count"], a["truth"]);
    assert_eq!(a["collisions"], 0);
    // The world before it: the uniform one, which knows no mission.
    let u = json(&[
        "mission", "Tomato", "2", "3", "8", "--world", "uniform", "--json",
    ]);
    assert_eq!(u["world"], "uniform seed 0");
    assert_eq!(u["count"], u["truth"]);
    // A generator file: its settings over the fit. Every slot of the mission beds filled
    // with the mission's species.
    let file = tmp("full_beds.toml");
    std::fs::write(
        &file,
        "mission_bed_plants = [0, 0, 0, 1]\nmission_species_on_mission_beds = 1.0\nfruitless_share = 0.0\n",
    )
    .unwrap();
    let f = json(&[
        "mission",
        "Tomato",
        "2",
        "--world",
        file.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(f["world"], "organisers seed 0");
    assert!(f["truth"].as_u64().unwrap() >= 3, "{f}");
    assert_eq!(f["count"], f["truth"]);
}

#[test]
fn bad_worlds_are_one_line_errors() {
    let bad = tmp("bad_world.toml");
    std::fs::write(&bad, "fruitless_share = 1.5\n").unwrap();
    let bad = bad.to_str().unwrap();
    let unknown = tmp("unknown_world.toml");
    std::fs::write(&unknown, "plants = 40\n").unwrap();
    let unknown = unknown.to_str().unwrap();
    for (args, needle) in [
        (
            &["mission", "Tomato", "2", "--world", "flat"][..],
            "world `flat` is neither a generator (organisers, uniform) nor a generator file",
        ),
        (
            &[
                "mission",
                "Tomato",
                "2",
                "--world",
                "uniform",
                "--scenario",
                "eval_4",
            ][..],
            "a scenario has its own plants",
        ),
        (
            &[
                "mission",
                "Tomato",
                "2",
                "--world",
                "uniform",
                "--procedural",
            ][..],
            "give --world or --procedural, not both",
        ),
        (
            &["mission", "Tomato", "2", "--world", bad][..],
            "`fruitless_share` is a share: it must be within 0..=1, not 1.5",
        ),
        (
            &["mission", "Tomato", "2", "--world", unknown][..],
            "unknown field `plants`",
        ),
        (
            &["eval", "--missions", "1", "--world", "flat"][..],
            "world `flat` is neither",
        ),
        (
            &[
                "render", "--bed", "2", "--side", "west", "--seed", "1", "--world", bad, "--truth",
                "t.json",
            ][..],
            "`fruitless_share` is a share",
        ),
        (
            &[
                "render",
                "--bed",
                "2",
                "--side",
                "west",
                "--mission",
                "Tomato 2",
                "--truth",
                "t.json",
            ][..],
            "a mission chooses the world of a seed: give --seed with it",
        ),
        (
            &[
                "render",
                "--bed",
                "2",
                "--side",
                "west",
                "--seed",
                "1",
                "--mission",
                "Apple 2",
                "--truth",
                "t.json",
            ][..],
            "unknown plant `Apple`",
        ),
    ] {
        assert_usage_error(&fruitcount(args), needle);
    }
}

#[test]
fn an_unwritable_plot_is_an_io_error() {
    let out = fruitcount(&["mission", "Tomato", "2", "--plot", "/nonexistent-dir/m.png"]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.starts_with("error: cannot write /nonexistent-dir/m.png"),
        "{err}"
    );
}

#[test]
fn faults_are_reported_with_what_the_mission_did() {
    let out = fruitcount(&[
        "mission",
        "Tomato",
        "2",
        "3",
        "8",
        "--scenario",
        "eval_4",
        "--fault",
        "frame_black=0.15",
        "--fault",
        "odometry_freeze=1",
    ]);
    assert_success(&out);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.starts_with("mission Tomato 2 3 8 (scenario eval_4): counted 11 of 11 (exact)"),
        "{text}"
    );
    assert!(text.contains("\nfaults: 1 injected, "), "{text}");
    assert!(
        text.contains("  injected odometry_freeze at t = "),
        "{text}"
    );
    assert!(text.contains(": black (bed "), "{text}");
    assert!(text.contains("recaptured on the way home"), "{text}");
    assert!(
        text.contains(": odometry_stale: held on dead reckoning; odometry back after 1.00 s"),
        "{text}"
    );
    assert!(!text.contains("INCOMPLETE"), "{text}");

    // A camera that never delivers: the count says it cannot be trusted, in text and JSON.
    let out = fruitcount(&[
        "mission",
        "Tomato",
        "2",
        "--scenario",
        "eval_4",
        "--fault",
        "frame_drop=1",
    ]);
    assert_success(&out);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains(
            "INCOMPLETE: bed 2 not counted from both sides; the count is not to be trusted"
        ),
        "{text}"
    );
    let j = json(&[
        "mission",
        "Tomato",
        "2",
        "--scenario",
        "eval_4",
        "--fault",
        "frame_drop=1",
        "--json",
    ]);
    assert_eq!(j["complete"], false);
    assert_eq!(j["incomplete_beds"], serde_json::json!([2]));
    assert_eq!(j["faults"]["noticed"].as_array().unwrap().len(), 6);
    // Without faults: complete, and no faults key.
    let j = json(&["mission", "Tomato", "2", "--scenario", "eval_4", "--json"]);
    assert_eq!(j["complete"], true);
    assert!(j.get("faults").is_none());
}

#[test]
fn the_shipped_field_profile_flies_and_bad_fault_inputs_are_one_line_errors() {
    let field = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/faults/field.toml");
    let out = fruitcount(&[
        "mission",
        "Tomato",
        "2",
        "--scenario",
        "eval_4",
        "--faults",
        field,
    ]);
    assert_success(&out);
    for (args, needle) in [
        (
            &["--fault", "frame_drip=0.5"][..],
            "unknown fault kind `frame_drip` (known: frame_drop,",
        ),
        (
            &["--fault", "frame_drop"][..],
            "`frame_drop` is not `kind=rate` or `kind.key=value`",
        ),
        (
            &["--fault", "frame_drop=2"][..],
            "frame_drop.rate is 2: expected 0 to 1",
        ),
        (
            &["--fault", "gust.speed=1"][..],
            "`gust` has no `speed` (it has ",
        ),
        (&["--fault", "gust=often"][..], "`often` is not a number"),
        (
            &["--faults", "/nonexistent/f.toml"][..],
            "cannot read /nonexistent/f.toml",
        ),
    ] {
        let mut all = vec!["mission", "Tomato", "2", "--scenario", "eval_4"];
        all.extend_from_slice(args);
        let out = fruitcount(&all);
        if args[0] == "--faults" {
            assert_eq!(out.status.code(), Some(1), "{args:?}");
            assert!(
                String::from_utf8_lossy(&out.stderr).contains(needle),
                "{args:?}"
            );
        } else {
            assert_usage_error(&out, needle);
        }
    }
    let bad = tmp("bad_faults.toml");
    std::fs::write(
        &bad,
        "[frame_drop]\nrate = 0.1\n[odometry_freeze]\nduration = 2\n",
    )
    .unwrap();
    let out = fruitcount(&[
        "mission",
        "Tomato",
        "2",
        "--scenario",
        "eval_4",
        "--faults",
        bad.to_str().unwrap(),
    ]);
    assert_usage_error(
        &out,
        "bad_faults.toml is not valid: line 4, column 1: unknown field `duration`",
    );
}

#[test]
fn a_face_no_pose_covers_is_flown_from_its_standard_view_and_named() {
    // Through the D435 the west wall aisle's view of bed 1, moved in from the wall, cuts off the
    // ends of its fruit area: the mission says so, flies it, and still counts exactly here.
    let out = fruitcount(&["mission", "Tomato", "1", "--camera", "realsense_d435"]);
    assert_success(&out);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("\n  uncovered: bed 1 west: no pose covers the face (the standard view's level frame cuts off part of its fruit area); flown from the standard view\n"),
        "{text}"
    );
    assert!(text.contains("(exact)"), "{text}");
    let out = fruitcount(&[
        "mission",
        "Tomato",
        "1",
        "--camera",
        "realsense_d435",
        "--json",
    ]);
    assert_success(&out);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        v["uncovered"],
        serde_json::json!([{"face": "bed 1 west", "why": "the standard view's level frame cuts off part of its fruit area"}])
    );
    // `plan` names the same face.
    let plan = fruitcount(&[
        "plan",
        "Tomato",
        "1",
        "--camera",
        "realsense_d435",
        "--json",
    ]);
    let plan: serde_json::Value = serde_json::from_slice(&plan.stdout).unwrap();
    assert_eq!(plan["uncovered"], v["uncovered"]);
    // The ideal camera covers both faces: no key, no line.
    let out = fruitcount(&["mission", "Tomato", "1", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v.get("uncovered").is_none());
}
