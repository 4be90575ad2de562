//! The organisers-like generator against the organisers' own seven worlds: the statistics of
//! 1 000 generated worlds (for the seven scenarios' missions in turn) against those measured

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
//! from the scenario files, within the bounds stated here and in `docs/world.md`.

use fruitcount_sim::{BedId, OrganisersWorlds, PlantConfig, PlantLibrary, ScenarioMission};
use std::collections::HashSet;

/// One world's statistics.
#[derive(Debug, Default, Clone, Copy)]
struct Stats {
    plants: f64,
    distinct_models: f64,
    mission_species_per_mission_bed: f64,
    mission_species_per_other_bed: f64,
    empty_beds: f64,
    empty_mission_beds: f64,
    plus_yaw_share: f64,
}

fn stats(c: &PlantConfig, m: &ScenarioMission) -> Stats {
    let on = |b: BedId| m.beds.contains(&b);
    let of_species = |mission_bed: bool| {
        c.plants
            .iter()
            .filter(|p| on(p.bed) == mission_bed && p.model.species == Some(m.plant))
            .count() as f64
    };
    let occupied: HashSet<BedId> = c.plants.iter().map(|p| p.bed).collect();
    let n_mission = m.beds.len() as f64;
    Stats {
        plants: c.plants.len() as f64,
        distinct_models: c
            .plants
            .iter()
            .map(|p| p.model.name.as_str())
            .collect::<HashSet<_>>()
            .len() as f64,
        mission_species_per_mission_bed: of_species(true) / n_mission,
        mission_species_per_other_bed: of_species(false) / (27.0 - n_mission),
        empty_beds: (27 - occupied.len()) as f64,
        empty_mission_beds: m.beds.iter().filter(|b| !occupied.contains(b)).count() as f64,
        plus_yaw_share: c.plants.iter().filter(|p| p.yaw > 0.0).count() as f64
            / c.plants.len() as f64,
    }
}

fn mean(all: &[Stats]) -> Stats {
    let n = all.len() as f64;
    let mut s = Stats::default();
    for a in all {
        s.plants += a.plants / n;
        s.distinct_models += a.distinct_models / n;
        s.mission_species_per_mission_bed += a.mission_species_per_mission_bed / n;
        s.mission_species_per_other_bed += a.mission_species_per_other_bed / n;
        s.empty_beds += a.empty_beds / n;
        s.empty_mission_beds += a.empty_mission_beds / n;
        s.plus_yaw_share += a.plus_yaw_share / n;
    }
    s
}

#[test]
fn generated_worlds_have_the_statistics_of_the_organisers_worlds() {
    let library = PlantLibrary::icuas24().unwrap();
    let scenarios: Vec<PlantConfig> = PlantConfig::builtin_names()
        .into_iter()
        .map(|n| PlantConfig::load(n, &library).unwrap())
        .collect();
    assert_eq!(scenarios.len(), 7);
    let files: Vec<Stats> = scenarios
        .iter()
        .map(|c| stats(c, c.mission.as_ref().unwrap()))
        .collect();
    let settings = OrganisersWorlds::default();
    let generated: Vec<Stats> = (0..1000u64)
        .map(|seed| {
            let m = scenarios[seed as usize % 7].mission.as_ref().unwrap();
            let c = PlantConfig::organisers(seed, Some(m), &settings, &library).unwrap();
            assert_eq!(c.mission.as_ref(), Some(m));
            stats(&c, m)
        })
        .collect();
    let (f, g) = (mean(&files), mean(&generated));
    eprintln!("the seven worlds: {f:?}\ngenerated:        {g:?}");
    let within = |what: &str, file: f64, generated: f64, tolerance: f64| {
        assert!(
            (file - generated).abs() <= tolerance,
            "{what}: the organisers' worlds {file:.3}, generated {generated:.3} (bound ±{tolerance})"
        );
    };
    within("plants per world", f.plants, g.plants, 0.10 * f.plants);
    within(
        "distinct models per world",
        f.distinct_models,
        g.distinct_models,
        0.10 * f.distinct_models,
    );
    within(
        "mission species per mission bed",
        f.mission_species_per_mission_bed,
        g.mission_species_per_mission_bed,
        0.10 * f.mission_species_per_mission_bed,
    );
    within(
        "mission species per other bed",
        f.mission_species_per_other_bed,
        g.mission_species_per_other_bed,
        0.05,
    );
    within("empty beds per world", f.empty_beds, g.empty_beds, 1.5);
    within(
        "share of yaw +1.5707",
        f.plus_yaw_share,
        g.plus_yaw_share,
        0.03,
    );
    assert_eq!(f.empty_mission_beds, 0.0);
    assert_eq!(g.empty_mission_beds, 0.0, "a mission bed was left empty");
    // The spread, not only the mean: the generated worlds' middle 90 % of plant counts and of
    // distinct models overlaps the organisers' range.
    let spread = |key: fn(&Stats) -> f64| {
        let mut v: Vec<f64> = generated.iter().map(key).collect();
        v.sort_by(f64::total_cmp);
        let fv: Vec<f64> = files.iter().map(key).collect();
        let lo = fv.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = fv.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        (v[50], v[949], lo, hi)
    };
    for (what, key) in [
        ("plants", (|s: &Stats| s.plants) as fn(&Stats) -> f64),
        ("distinct models", |s: &Stats| s.distinct_models),
    ] {
        let (p5, p95, lo, hi) = spread(key);
        eprintln!("{what}: generated 5-95 % {p5}..{p95}, the seven {lo}..{hi}");
        assert!(
            p5 <= hi && p95 >= lo && p5 >= lo - 0.25 * lo && p95 <= hi + 0.25 * hi,
            "{what}: generated 5-95 % {p5}..{p95} against the organisers' {lo}..{hi}"
        );
    }
}

#[test]
fn without_a_mission_the_generator_draws_one() {
    let library = PlantLibrary::icuas24().unwrap();
    let settings = OrganisersWorlds::default();
    for seed in 0..50 {
        let c = PlantConfig::organisers(seed, None, &settings, &library).unwrap();
        let m = c.mission.as_ref().unwrap();
        assert!((6..=9).contains(&m.beds.len()), "{:?}", m.beds);
        assert!(m.beds.windows(2).all(|w| w[0] < w[1]));
        let again = PlantConfig::organisers(seed, None, &settings, &library).unwrap();
        assert_eq!(c, again, "seed {seed} is not reproducible");
    }
}

#[test]
fn settings_out_of_range_are_refused_by_name() {
    let cases: [(&str, &str); 8] = [
        (
            "mission_species_elsewhere = 1.5",
            "`mission_species_elsewhere` is a share",
        ),
        ("fruitless_share = -0.1", "`fruitless_share` is a share"),
        (
            "mission_species_on_mission_beds = 0.9\nfruitless_share = 0.2",
            "more than all the plants",
        ),
        ("mission_bed_plants = [0, 1, 1, 1, 1]", "a bed has 3 slots"),
        ("other_bed_plants = [0, 0]", "has no weight above 0"),
        (
            "models_per_species = [0, 0, 0, 0, 0, 1]",
            "a species has 5 models",
        ),
        ("model_numbers = [0, 7]", "`model_numbers` must be"),
        ("mission_beds = [9, 6]", "`mission_beds` must be"),
    ];
    for (text, want) in cases {
        let e = OrganisersWorlds::from_toml_str(text, "gen.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains(want) && e.contains("gen.toml"), "{text}: {e}");
    }
    let e = OrganisersWorlds::from_toml_str("plants = 3", "gen.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("unknown field"), "{e}");
    let given = OrganisersWorlds::from_toml_str("fruitless_share = 0.2", "gen.toml").unwrap();
    assert_eq!(given.fruitless_share, 0.2);
    assert_eq!(
        given.model_numbers,
        OrganisersWorlds::default().model_numbers
    );
}
