//! The evaluation: the scheduler's distributions and determinism, the summary tables against
//! hand-computed values, and reading results files.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use fruitcount::eval::{
    EvalSpec, Outcome, Strategy, Summary, check_records, read_records, schedule,
};
use fruitcount::settings::Settings;
use fruitcount::sim::Species;

#[test]
fn the_scheduler_is_a_pure_function_of_seed_and_index() {
    for i in 0..50 {
        assert_eq!(schedule(7, i), schedule(7, i));
        let s = schedule(7, i);
        let beds: Vec<u8> = s.spec.beds.iter().map(|b| b.get()).collect();
        assert!(!beds.is_empty() && beds.len() <= 27);
        assert!(beds.windows(2).all(|w| w[0] < w[1]), "{beds:?}");
        assert!(beds.iter().all(|b| (1..=27).contains(b)));
    }
    // Other indices and other seeds give other missions.
    let a: Vec<_> = (0..20).map(|i| schedule(7, i)).collect();
    let b: Vec<_> = (0..20).map(|i| schedule(8, i)).collect();
    assert_ne!(a, b);
    assert!(a.windows(2).all(|w| w[0] != w[1]));
}

/// Pearson's χ² statistic of observed counts against equal expected counts.
fn chi2(counts: &[usize]) -> f64 {
    let n: usize = counts.iter().sum();
    let e = n as f64 / counts.len() as f64;
    counts.iter().map(|&c| (c as f64 - e).powi(2) / e).sum()
}

#[test]
fn species_lengths_and_beds_are_uniform() {
    let n = 27_000u64;
    let mut species = [0usize; 3];
    let mut lengths = [0usize; 27];
    let mut beds = [0usize; 27];
    let mut total_beds = 0usize;
    for i in 0..n {
        let s = schedule(2024, i);
        species[Species::ALL
            .iter()
            .position(|&p| p == s.spec.plant)
            .unwrap()] += 1;
        lengths[s.spec.beds.len() - 1] += 1;
        total_beds += s.spec.beds.len();
        for b in &s.spec.beds {
            beds[b.index()] += 1;
        }
    }
    // χ² critical values at p = 0.001: 13.82 (2 degrees of freedom), 54.05 (26).
    assert!(chi2(&species) < 13.82, "species {species:?}");
    assert!(chi2(&lengths) < 54.05, "lengths {lengths:?}");
    // Given its length, a mission's beds are a uniform subset: every bed is equally likely.
    assert!(chi2(&beds) < 54.05, "beds {beds:?}");
    // The mean length is 14.
    let mean = total_beds as f64 / n as f64;
    let sd = (((27.0f64 * 27.0 - 1.0) / 12.0) / n as f64).sqrt();
    assert!((mean - 14.0).abs() < 5.0 * sd, "mean length {mean}");
}

fn line(
    index: u64,
    beds: &[u8],
    count: usize,
    truth: usize,
    points: [f64; 4],
    extra: &str,
) -> String {
    let [f, t, d, c] = points;
    let total = if extra.contains("\"void\":\"") {
        0.0
    } else {
        f + t + d - c
    };
    let per_bed: Vec<String> = beds
        .iter()
        .map(|b| format!(r#"{{"bed":{b},"count":0,"truth":0,"sides_seen":2}}"#))
        .collect();
    format!(
        r#"{{"index":{index},"eval_seed":5,"seed":{index},"strategy":"default","plant":"Tomato","beds":{beds:?},"count":{count},"truth":{truth},"per_bed":[{}],"time_s":100.0,"distance_m":150.0,"collisions":{},"void":null,"points":{{"fruit":{f},"time":{t},"distance":{d},"collision":{c},"total":{total}}}{extra}}}"#,
        per_bed.join(","),
        (c / 25.0) as usize,
    )
}

#[test]
fn the_tables_of_a_hand_made_results_file() {
    let dir = std::env::temp_dir().join(format!("fruitcount-eval-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("hand.jsonl");
    // Three missions: a perfect one (50 + 25 + 25), one off by one with a collision, and one
    // with a bed seen from one side only.
    let text = [
        line(
            0,
            &[1, 2],
            10,
            10,
            [50.0, 25.0, 25.0, 0.0],
            r#","bound":{"views":{"distance_m":90.0,"time_s":40.0,"best":125.0},"anywhere":{"distance_m":50.0,"time_s":10.0,"best":200.0}}"#,
        ),
        line(1, &[3], 9, 10, [30.0, 20.0, 10.0, 25.0], ""),
        line(2, &[4, 5, 6], 5, 5, [50.0, 10.0, 5.0, 0.0], "").replace(
            r#"{"bed":6,"count":0,"truth":0,"sides_seen":2}"#,
            r#"{"bed":6,"count":0,"truth":0,"sides_seen":1}"#,
        ),
    ]
    .join("\n")
        + "\n";
    std::fs::write(&path, &text).unwrap();
    let records = read_records(&path).unwrap();
    assert_eq!(records.len(), 3);
    let s = Summary::of(&records).unwrap();
    assert_eq!(s.missions, 3);
    assert!((s.mean.fruit - 130.0 / 3.0).abs() < 1e-12);
    assert!((s.mean.time - 55.0 / 3.0).abs() < 1e-12);
    assert!((s.mean.distance - 40.0 / 3.0).abs() < 1e-12);
    assert!((s.mean.collision - 25.0 / 3.0).abs() < 1e-12);
    // Totals 100, 35, 65.
    assert!((s.mean.total - 200.0 / 3.0).abs() < 1e-12);
    assert_eq!(s.with_collisions.missions, 1);
    assert_eq!(s.counting_errors.missions, 1);
    assert_eq!(s.missing_beds.missions, 1);
    assert_eq!(s.voided.missions, 0);
    assert!((s.counting_errors.share - 1.0 / 3.0).abs() < 1e-12);
    assert!((s.mean_beds - 2.0).abs() < 1e-12);
    let text = s.text();
    assert!(text.contains("p   (total)         66.67"), "{text}");
    assert!(text.contains("counting errors      1   33.33 %"), "{text}");
    // Only the first record has bounds: the means are its own, beside its total.
    let b = s.bound.unwrap();
    assert_eq!(b.missions, 1);
    assert_eq!(
        (b.achieved, b.views_best, b.anywhere_best),
        (100.0, 125.0, 200.0)
    );
    assert!(
        text.contains("best possible (mean of 1 missions): 125.00 through the plans' views (≥ 40.0 s, ≥ 90.0 m; achieved 100.00 = 80 % of it"),
        "{text}"
    );

    // The hand-made missions are not what seed 5 schedules: resuming from them is refused.
    let spec = EvalSpec {
        missions: 3,
        seed: 5,
        settings: Settings::default(),
    };
    let err = check_records(&path, &records, &spec)
        .unwrap_err()
        .to_string();
    assert!(err.contains("is not the one seed 5 schedules"), "{err}");
    let other = EvalSpec {
        seed: 6,
        ..spec.clone()
    };
    let err = check_records(&path, &records, &other)
        .unwrap_err()
        .to_string();
    assert!(err.contains("holds missions of seed 5, not 6"), "{err}");

    // Garbage is refused with its line number.
    std::fs::write(
        &path,
        format!(
            "{}\nnot json\n",
            line(0, &[1], 1, 1, [50.0, 0.0, 0.0, 0.0], "")
        ),
    )
    .unwrap();
    let err = read_records(&path).unwrap_err().to_string();
    assert!(err.contains("line 2 is not a mission record"), "{err}");
    // An unterminated last line is an interrupted write.
    std::fs::write(
        &path,
        format!(
            "{}\n{{\"index\":1,",
            line(0, &[1], 1, 1, [50.0, 0.0, 0.0, 0.0], "")
        ),
    )
    .unwrap();
    // It is left out (a resume cuts it off and flies its mission again).
    let records = read_records(&path).unwrap();
    assert_eq!(records.len(), 1);
    assert_eq!(records[0].index, 0);
    // But a whole record that only lacks its newline (written by hand) is kept.
    std::fs::write(
        &path,
        format!(
            "{}\n{}",
            line(0, &[1], 1, 1, [50.0, 0.0, 0.0, 0.0], ""),
            line(1, &[3], 9, 10, [30.0, 20.0, 10.0, 25.0], "")
        ),
    )
    .unwrap();
    assert_eq!(read_records(&path).unwrap().len(), 2);
    // A terminated last line that is not a record is not a write cut short: an error.
    std::fs::write(
        &path,
        format!(
            "{}
{{\"index\":1,\n",
            line(0, &[1], 1, 1, [50.0, 0.0, 0.0, 0.0], "")
        ),
    )
    .unwrap();
    let err = read_records(&path).unwrap_err().to_string();
    assert!(err.contains("line 2 is not a mission record"), "{err}");
}

#[test]
fn a_record_is_what_the_scheduler_and_the_mission_give() {
    // The shortest of the first missions of seed 3, flown with both strategies.
    let i = (0..40)
        .min_by_key(|&i| schedule(3, i).spec.beds.len())
        .unwrap();
    let (line, record): (String, Outcome) =
        fruitcount::eval::fly_scheduled(3, i, &Settings::default()).unwrap();
    let s = schedule(3, i);
    assert_eq!(record.index, i);
    assert_eq!(record.eval_seed, 3);
    assert_eq!(record.seed, s.world_seed);
    assert_eq!(
        record.beds,
        s.spec.beds.iter().map(|b| b.get()).collect::<Vec<_>>()
    );
    assert_eq!(record.count, record.truth);
    assert!(line.contains("\"collision_events\""));
    let (_, paper) =
        fruitcount::eval::fly_scheduled(3, i, &Settings::with_strategy(Strategy::Paper)).unwrap();
    assert_eq!(paper.count, paper.truth);
    // The default chooses its views and the paper's flies the standard ones: they share the
    // bound from anywhere, each has its own through its views, and neither beats its own.
    let (b_default, b_paper) = (record.bound.unwrap(), paper.bound.unwrap());
    assert_eq!(b_paper.anywhere, b_default.anywhere);
    assert_ne!(b_paper.views, b_default.views);
    for (r, b) in [(&record, b_default), (&paper, b_paper)] {
        assert!(
            b.views.time_s <= r.time_s && b.views.distance_m <= r.distance_m,
            "{b:?}"
        );
        assert!(
            b.views.best >= r.points.total && b.anywhere.best >= r.points.total,
            "{b:?}"
        );
    }
    // The paper's stops take longer. (By less than its second's hover per viewpoint on this
    // one-bed mission: the default nearly stops at the two faces of one aisle too, to turn,
    // and its steady passes there cost it about as much.)
    assert!(
        paper.time_s > record.time_s,
        "{} vs {}",
        paper.time_s,
        record.time_s
    );
    assert!(paper.points.time < record.points.time);
    // Other settings are written into the line, and a file of other settings is refused.
    let mut fast = Settings::default();
    fast.set("steady", "0").unwrap();
    let (fast_line, fast_record) = fruitcount::eval::fly_scheduled(3, i, &fast).unwrap();
    assert!(fast_line.contains("\"settings\":{"), "{fast_line}");
    assert!(!line.contains("\"settings\""));
    assert_eq!(fast_record.count, fast_record.truth);
    assert!(
        fast_record.time_s < record.time_s,
        "passing without the steady windows is quicker"
    );
    let dir = std::env::temp_dir().join(format!("fruitcount-settings-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("fast.jsonl");
    std::fs::write(&path, format!("{fast_line}\n")).unwrap();
    let records = read_records(&path).unwrap();
    let plain = EvalSpec {
        missions: 40,
        seed: 3,
        settings: Settings::default(),
    };
    let err = check_records(&path, &records, &plain)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("holds missions of settings {\"height_offset\""),
        "{err}"
    );
    let same = EvalSpec {
        settings: fast,
        ..plain
    };
    assert_eq!(check_records(&path, &records, &same).unwrap(), vec![i]);
}

#[test]
fn comparing_two_results_files_mission_by_mission() {
    let dir = std::env::temp_dir().join(format!("fruitcount-cmp-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("a.jsonl");
    let text = [
        line(0, &[1], 1, 1, [50.0, 25.0, 25.0, 0.0], ""),
        line(1, &[2], 1, 1, [30.0, 5.0, 0.0, 0.0], ""),
        line(2, &[3], 1, 1, [50.0, 10.0, 5.0, 0.0], ""),
        line(3, &[4], 1, 1, [50.0, 10.0, 5.0, 0.0], ""),
    ]
    .join("\n");
    std::fs::write(&path, text).unwrap();
    let a = read_records(&path).unwrap();
    // b: mission 0 scores 90 (a wins), 1 the same 35, 2 scores 70 (a loses); b lacks mission 3.
    let mut b = a[..3].to_vec();
    b[0].points.total = 90.0;
    b[2].points.total = 70.0;
    let c = fruitcount::eval::Comparison::of(&a, &b);
    assert_eq!((c.common, c.wins, c.ties, c.losses), (3, 1, 1, 1));
    assert!((c.ratio_of_means - 200.0 / 195.0).abs() < 1e-12);
    // Ratios 100/90, 35/35, 65/70: the median is 1.
    assert_eq!(c.median_ratio, Some(1.0));
    let names = vec!["a".to_string(), "b".to_string()];
    let sa = Summary::of(&a).unwrap();
    let sb = Summary::of(&b).unwrap();
    let text = fruitcount::eval::comparison_text(&names, &[sa, sb], &[c]);
    assert!(
        text.contains("a against b: 3 common missions, better on 1, equal on 1, worse on 1"),
        "{text}"
    );
    assert!(
        text.contains("  missions                    4          3"),
        "{text}"
    );
}

#[test]
fn a_file_of_the_uniform_worlds_resumes_only_with_world_uniform() {
    let dir = std::env::temp_dir().join(format!("fruitcount-eval-world-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("old.jsonl");
    // Mission 0 of seed 5 as a results line written before the organisers-like worlds.
    let s = schedule(5, 0);
    let beds: Vec<u8> = s.spec.beds.iter().map(|b| b.get()).collect();
    let text = line(0, &beds, 1, 1, [50.0, 0.0, 0.0, 0.0], "")
        .replace(r#""seed":0,"#, &format!(r#""seed":{},"#, s.world_seed))
        .replace(
            r#""plant":"Tomato""#,
            &format!(r#""plant":"{}""#, s.spec.plant.mission_name()),
        );
    let legacy = text.replace(
        r#""plant":"#,
        &format!(r#""world":"random seed {}","plant":"#, s.world_seed),
    );
    std::fs::write(&path, format!("{legacy}\n")).unwrap();
    let records = read_records(&path).unwrap();
    let spec = |settings| EvalSpec {
        missions: 1,
        seed: 5,
        settings,
    };
    let err = check_records(&path, &records, &spec(Settings::default()))
        .unwrap_err()
        .to_string();
    assert!(err.contains("resume it with --world uniform"), "{err}");
    let mut uniform = Settings::default();
    uniform.set("world", "uniform").unwrap();
    assert_eq!(
        check_records(&path, &records, &spec(uniform.clone())).unwrap(),
        vec![0]
    );
    // A line of today's organisers-like world resumes with the defaults, not with uniform.
    let today = text.replace(
        r#""plant":"#,
        &format!(r#""world":"organisers seed {}","plant":"#, s.world_seed),
    );
    std::fs::write(&path, format!("{today}\n")).unwrap();
    let records = read_records(&path).unwrap();
    assert_eq!(
        check_records(&path, &records, &spec(Settings::default())).unwrap(),
        vec![0]
    );
    let err = check_records(&path, &records, &spec(uniform))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("holds missions of settings the defaults"),
        "{err}"
    );
    // An unknown world and generator settings out of range are refused by name.
    let mut s = Settings::default();
    let e = s.set("world", "flat").unwrap_err().to_string();
    assert!(
        e.contains("world must be one of organisers, uniform"),
        "{e}"
    );
    let e = s
        .set("generator.fruitless_share", "2")
        .unwrap_err()
        .to_string();
    assert!(e.contains("`fruitless_share` is a share"), "{e}");
    // Written as the generator's own type, as detector and camera overrides are: 0 is 0.0.
    let (mut a, mut b) = (Settings::default(), Settings::default());
    a.set("generator.fruitless_share", "0").unwrap();
    b.set("generator.fruitless_share", "0.0").unwrap();
    assert_eq!(a, b);
    s.set("generator.fruitless_share", "0.2").unwrap();
    let e = s.set("world", "uniform").unwrap_err().to_string();
    assert!(e.contains("not with world = uniform"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
