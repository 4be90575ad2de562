//! `fruitcount plan`: text, JSON, CSV and SVG outputs, and bad inputs.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;
use common::*;

#[test]
fn plans_tomato_2_3_8() {
    let out = fruitcount(&["plan", "Tomato", "2", "3", "8"]);
    assert_success(&out);
    let text = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<&str> = text.lines().collect();
    assert!(
        lines[0].starts_with("plan for Tomato 2 3 8: 6 viewpoints, planned in "),
        "{text}"
    );
    assert!(
        lines[1].trim_start().starts_with("route: start → bed ") && lines[1].ends_with("→ start"),
        "{text}"
    );
    assert!(
        lines[2].contains(" m, duration ") && lines[2].contains("(planned, not flown)"),
        "{text}"
    );
    // Each face's view chosen among those that cover it: how many, a face and in all.
    let views = lines[3].trim_start();
    assert!(
        views.starts_with("views: each face's chosen among the viewpoints that cover it ("),
        "{text}"
    );
    let counts: Vec<usize> = views
        .split(|c: char| !c.is_ascii_digit())
        .filter_map(|w| w.parse().ok())
        .collect();
    assert!(
        counts.len() == 3 && counts[0] >= 1 && counts[0] <= counts[1] && counts[2] >= 6 * counts[0],
        "{text}"
    );
    assert!(
        lines[4]
            .trim_start()
            .starts_with("bound: no flight through these views is shorter than "),
        "{text}"
    );
}

#[test]
fn json_csv_and_svg() {
    let (csv, svg) = (tmp("p.csv"), tmp("p.svg"));
    let out = fruitcount(&[
        "plan",
        "eggplant",
        "8",
        "3",
        "--json",
        "--csv",
        csv.to_str().unwrap(),
        "--svg",
        svg.to_str().unwrap(),
    ]);
    assert_success(&out);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["plant"], "Eggplant");
    assert_eq!(v["beds"], serde_json::json!([3, 8]), "beds are sorted");
    assert_eq!(v["order"].as_array().unwrap().len(), 4);
    let duration = v["duration_s"].as_f64().unwrap();
    assert!(v["length_m"].as_f64().unwrap() > 10.0 && duration > 10.0);
    let traj = v["trajectory"].as_array().unwrap();
    assert!(
        (traj.len() as f64 - (duration * 100.0 + 1.0)).abs() <= 1.0,
        "100 Hz: {} samples for {duration} s",
        traj.len()
    );
    for key in [
        "t",
        "position",
        "yaw",
        "velocity",
        "yaw_rate",
        "acceleration",
        "yaw_acceleration",
    ] {
        assert!(traj[1].get(key).is_some(), "{key}");
    }
    let vps = v["viewpoints"].as_array().unwrap();
    assert!(
        vps.windows(2)
            .all(|w| w[0]["t"].as_f64() < w[1]["t"].as_f64())
    );
    assert!(v["waypoints"].as_array().unwrap().len() >= 5);
    // The bounds: below the plan, through its views and from anywhere.
    let b = &v["bound"];
    let f = |k: &str, m: &str| b[k][m].as_f64().unwrap();
    for k in ["views", "anywhere"] {
        assert!(f(k, "distance_m") <= v["length_m"].as_f64().unwrap(), "{b}");
        assert!(f(k, "time_s") <= duration && f(k, "best") > 50.0, "{b}");
    }
    let csv = std::fs::read_to_string(&csv).unwrap();
    assert!(csv.starts_with("t,x,y,z,yaw,vx,vy,vz,yaw_rate,ax,ay,az,yaw_acc\n"));
    assert_eq!(csv.lines().count(), traj.len() + 1);
    let svg = std::fs::read_to_string(&svg).unwrap();
    assert!(
        svg.starts_with("<svg") && svg.contains("<polyline") && svg.trim_end().ends_with("</svg>")
    );
    // Each of the 4 views with the face it covers (a thick green line and two lines of sight),
    // and the candidates as grey dots.
    assert_eq!(
        svg.matches("stroke=\"#2a8a2a\" stroke-width=\"4\"").count(),
        4
    );
    assert_eq!(
        svg.matches("stroke=\"#2a8a2a\" stroke-width=\"0.7\"")
            .count(),
        8
    );
    assert!(svg.matches("fill=\"#999\"").count() > 4, "{svg}");
}

#[test]
fn bad_inputs() {
    assert_usage_error(
        &fruitcount(&["plan", "Banana", "2"]),
        "Tomato, Pepper or Eggplant",
    );
    assert_usage_error(&fruitcount(&["plan", "Tomato", "28"]), "28");
    assert_usage_error(&fruitcount(&["plan", "Tomato", "0"]), "0");
    assert_usage_error(&fruitcount(&["plan", "Tomato", "-3"]), "-3");
    assert_usage_error(
        &fruitcount(&["plan", "Tomato", "2", "2"]),
        "bed 2 is listed twice",
    );
    assert_usage_error(
        &fruitcount(&["plan", "Tomato", "2", "--standoff", "-1"]),
        "the standoff must be positive and the height finite",
    );
    assert_usage_error(
        &fruitcount(&["plan", "Tomato", "2", "--view-speed", "-1"]),
        "the view speed must be a finite value ≥ 0, not -1",
    );
    assert_clap_error(&fruitcount(&["plan", "Tomato"]), "<BEDS>");
    assert_clap_error(&fruitcount(&["plan", "Tomato", "two"]), "two");
    // A standoff that puts the viewpoints outside the arena.
    assert_usage_error(
        &fruitcount(&["plan", "Tomato", "2", "--standoff", "5"]),
        "arena",
    );
}

#[test]
fn plans_for_a_camera_and_names_the_faces_no_pose_covers() {
    // The ideal camera (named or not) plans as before, every face covered.
    let ideal = fruitcount(&["plan", "Tomato", "1", "19", "--json"]);
    assert_success(&ideal);
    let named = fruitcount(&["plan", "Tomato", "1", "19", "--json", "--camera", "ideal"]);
    assert_success(&named);
    let strip = |o: &Output| {
        let mut v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        v.as_object_mut().unwrap().remove("uncovered");
        v
    };
    assert_eq!(strip(&ideal), strip(&named));
    let ideal: serde_json::Value = serde_json::from_slice(&ideal.stdout).unwrap();
    assert!(ideal.get("uncovered").is_none(), "{}", ideal["uncovered"]);
    // Through the D435 the wall aisles' views, moved in from the walls, cut off the ends of
    // beds 1 and 19's outer faces: named, and flown from the standard view.
    let out = fruitcount(&["plan", "Tomato", "1", "19", "--camera", "realsense_d435"]);
    assert_success(&out);
    let text = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<&str> = text
        .lines()
        .filter(|l| l.trim_start().starts_with("uncovered: "))
        .collect();
    assert_eq!(
        lines,
        [
            "  uncovered: bed 1 west, bed 19 east: no pose covers the face (the standard view's level frame cuts off part of its fruit area); flown from the standard view"
        ],
        "{text}"
    );
    let out = fruitcount(&[
        "plan",
        "Tomato",
        "1",
        "19",
        "--camera",
        "realsense_d435",
        "--json",
    ]);
    assert_success(&out);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let faces: Vec<&str> = v["uncovered"]
        .as_array()
        .unwrap()
        .iter()
        .map(|u| u["face"].as_str().unwrap())
        .collect();
    assert_eq!(faces, ["bed 1 west", "bed 19 east"]);
    // The views are the D435's: fitted to it and chosen for it.
    assert_ne!(v["viewpoints"], ideal["viewpoints"]);
    // Bad cameras.
    assert_usage_error(
        &fruitcount(&["plan", "Tomato", "2", "--camera", "fisheye"]),
        "camera `fisheye` is neither a shipped profile (ideal, realsense_d435, harsh) nor a file",
    );
    let bad = tmp("bad_camera.toml");
    std::fs::write(&bad, "exposure_time_s = -1\n").unwrap();
    assert_usage_error(
        &fruitcount(&["plan", "Tomato", "2", "--camera", bad.to_str().unwrap()]),
        "bad_camera.toml",
    );
}
