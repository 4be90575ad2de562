//! The settings of an evaluation: one structure from the command line (`--set`), TOML files and
//! JSON (Python, sweeps), with its defaults, its ranges and its unknown keys refused.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use fruitcount::eval::Strategy;
use fruitcount::mission::MissionOptions;
use fruitcount::settings::Settings;

#[test]
fn the_defaults_change_nothing() {
    let s = Settings::default();
    assert!(s.is_default_but_strategy());
    let mut o = MissionOptions::seeded(7);
    s.apply(&mut o).unwrap();
    let mut plain = MissionOptions::seeded(7);
    Strategy::Default.apply(&mut plain);
    assert_eq!(format!("{o:?}"), format!("{plain:?}"));
    assert_eq!(
        s.to_toml().unwrap(),
        "strategy = \"default\"\nstandoff = 3.0\nheight_offset = 0.7\nwind = 0.0\nodometry_noise = 0.0\n"
    );
}

#[test]
fn set_toml_and_json_agree() {
    let mut s = Settings::default();
    s.set_all(&[
        "strategy=paper".into(),
        "pass_speed=0.8".into(),
        "dwell = 0.5".into(),
        "steady=0.15".into(),
        "distance_weight=2.5".into(),
        "choose_views=true".into(),
        "stream_hz=10".into(),
        "standoff=3.2".into(),
        "height_offset=-0.2".into(),
        "wind=6".into(),
        "odometry_noise=0.01".into(),
        "detector.fruit_min_area_px=80".into(),
        "detector.tomato={h_min = 168, h_max = 8, s_min = 140, s_max = 235, v_min = 110, v_max = 255}".into(),
    ])
    .unwrap();
    assert_eq!(s.strategy, Strategy::Paper);
    assert_eq!(
        (s.pass_speed, s.dwell, s.steady),
        (Some(0.8), Some(0.5), Some(0.15))
    );
    let toml = s.to_toml().unwrap();
    assert_eq!(Settings::from_toml_str(&toml, "s.toml").unwrap(), s);
    assert_eq!(Settings::from_json(s.to_json()).unwrap(), s);
    let p = s.detector_params().unwrap();
    assert_eq!((p.fruit_min_area_px, p.tomato.h_min), (80.0, 168));
    let mut o = MissionOptions::seeded(1);
    s.apply(&mut o).unwrap();
    assert_eq!(
        (
            o.plan.view_speed,
            o.plan.dwell_s,
            o.plan.steady_m,
            o.plan.distance_weight
        ),
        (0.8, 0.5, 0.15, 2.5)
    );
    // The paper's strategy flies its standard views unless told otherwise.
    assert!(o.plan.choose_views);
    let mut paper = MissionOptions::seeded(1);
    Settings {
        choose_views: None,
        ..s.clone()
    }
    .apply(&mut paper)
    .unwrap();
    assert!(!paper.plan.choose_views);
    assert_eq!(
        (o.view.standoff_m, o.view.height_above_plant_m),
        (3.2, -0.2)
    );
    assert_eq!(o.flight.disturbance.wind_force_n, 6.0);
    assert_eq!(o.detector.params().fruit_min_area_px, 80.0);
    assert_eq!((s.stream_hz, o.stream_hz), (10.0, 10.0));
    assert_eq!(MissionOptions::seeded(1).stream_hz, 0.0);
}

#[test]
fn bad_settings_name_the_key_and_change_nothing() {
    let mut s = Settings::default();
    for (item, needle) in [
        ("pass_sped=1", "unknown field `pass_sped`"),
        ("standoff=-1", "standoff must be in (0, 6] m, not -1"),
        (
            "pass_speed=9",
            "pass_speed must be at most the tracker's 5 m/s",
        ),
        ("wind=nan", "wind must be a finite number, not nan"),
        ("steady=-0.1", "steady must be a finite value ≥ 0, not -0.1"),
        (
            "steady=6",
            "steady must be at most 5 m on either side of a view",
        ),
        ("wind=-2", "wind must be a finite value ≥ 0, not -2"),
        (
            "distance_weight=-1",
            "distance_weight must be a finite value ≥ 0, not -1",
        ),
        (
            "distance_weight=inf",
            "distance_weight must be a finite number, not inf",
        ),
        (
            "stream_hz=51",
            "stream_hz must be a rate in Hz from 0 (off) to the 50 Hz control rate, not 51",
        ),
        ("stream_hz=-1", "stream_hz must be a rate in Hz"),
        ("strategy=fast", "unknown strategy `fast`"),
        ("choose_views=yes", "choose_views"),
        ("choose_views=1", "choose_views"),
        (
            "detector.fruit_min_aera_px=1",
            "unknown field `fruit_min_aera_px`",
        ),
        ("detector.fruit_median_px=4", "fruit_median_px"),
        ("flight.mass=3", "unknown setting `flight.mass`"),
        ("standoff", "is not key=value"),
    ] {
        let e = s.set_all(&[item.to_string()]).unwrap_err().to_string();
        assert!(e.contains(needle), "{item}: {e}");
        assert!(e.starts_with("settings: "), "{item}: {e}");
    }
    assert_eq!(s, Settings::default());
    // Fly-through capture with faults: its frames draw them too.
    let mut s = Settings::default();
    s.set_all(&["stream_hz=10".into(), "faults.frame_drop=0.1".into()])
        .unwrap();
    assert_eq!((s.stream_hz, s.faults.frame_drop.rate), (10.0, 0.1));
    let e = Settings::from_toml_str("wind = 2\nstandof = 3\n", "grid.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("grid.toml: line 2: unknown field `standof`"),
        "{e}"
    );
    let e = Settings::from_toml_str("standoff = 9\n", "grid.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("grid.toml: settings: standoff must be"), "{e}");
}
