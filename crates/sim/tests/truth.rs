//! Ground truth of the seven ICUAS scenarios, and the random and procedural configurations.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use fruitcount_sim::config::{PlantConfig, TEXTURE_VARIANTS};
use fruitcount_sim::{BedId, PlantLibrary, Species, World};

/// `per_bed_counts_from_models` of scenario_missions.csv (the figures), per scenario.
const EXPECTED: [(&str, &str, &[u8], &[u32]); 7] = [
    (
        "eval_1",
        "Eggplant",
        &[1, 6, 13, 15, 17, 19, 25],
        &[1, 3, 5, 3, 4, 0, 2],
    ),
    (
        "eval_2",
        "Tomato",
        &[1, 3, 5, 7, 8, 13, 18, 21, 25],
        &[7, 4, 0, 9, 5, 6, 3, 3, 4],
    ),
    (
        "eval_3",
        "Pepper",
        &[3, 8, 20, 21, 22, 23, 24, 27],
        &[4, 4, 7, 6, 7, 7, 4, 6],
    ),
    (
        "eval_4",
        "Tomato",
        &[2, 6, 14, 16, 18, 20, 24, 26],
        &[7, 5, 0, 8, 4, 5, 5, 8],
    ),
    (
        "eval_5",
        "Eggplant",
        &[1, 7, 12, 13, 16, 23, 24, 26, 27],
        &[2, 3, 6, 2, 6, 3, 7, 4, 1],
    ),
    (
        "eval_6",
        "Pepper",
        &[3, 8, 10, 14, 16, 18, 22, 23, 26],
        &[7, 9, 2, 4, 7, 5, 11, 6, 8],
    ),
    (
        "default",
        "Pepper",
        &[10, 11, 14, 21, 23, 24],
        &[4, 4, 11, 8, 5, 3],
    ),
];

#[test]
fn the_seven_scenarios_have_the_figures_truth() {
    for (name, plant, beds, counts) in EXPECTED {
        let world = World::scenario(name).unwrap();
        let mission = world.config.mission.clone().unwrap();
        assert_eq!(mission.plant, plant.parse::<Species>().unwrap(), "{name}");
        let beds: Vec<BedId> = beds
            .iter()
            .map(|b| BedId::new(i64::from(*b)).unwrap())
            .collect();
        assert_eq!(mission.beds, beds, "{name}");
        let truth = world.truth(mission.plant, &mission.beds);
        let got: Vec<u32> = truth.per_bed.iter().map(|(_, c)| *c).collect();
        assert_eq!(got, counts, "{name}");
        assert_eq!(truth.total, counts.iter().sum::<u32>());
    }
}

#[test]
fn the_seven_scenarios_match_the_competition_truths() {
    let missions = common::records("truths.toml", "mission");
    assert_eq!(missions.len(), 7);
    for row in missions {
        let name = common::text(&row, "scenario");
        let world = World::scenario(name).unwrap();
        let species: Species = common::text(&row, "species").parse().unwrap();
        let beds: Vec<BedId> = common::nums(&row, "beds")
            .iter()
            .map(|&b| BedId::new(b as i64).unwrap())
            .collect();
        let want: Vec<u32> = common::nums(&row, "per_bed")
            .iter()
            .map(|&c| c as u32)
            .collect();
        let truth = world.truth(species, &beds);
        assert_eq!(
            truth.per_bed.iter().map(|(_, c)| *c).collect::<Vec<_>>(),
            want,
            "{name}"
        );
        assert_eq!(truth.total, common::num(&row, "total") as u32, "{name}");
        // The scenario file's own mission is that mission.
        let own = world.config.mission.clone().unwrap();
        assert_eq!((own.plant, own.beds), (species, beds), "{name}");
    }
    // And every bed of every species.
    let beds = common::records("truths.toml", "bed");
    assert_eq!(beds.len(), 7 * 27);
    for row in beds {
        let name = common::text(&row, "scenario");
        let world = World::scenario(name).unwrap();
        let bed = BedId::new(common::num(&row, "bed") as i64).unwrap();
        let want = common::nums(&row, "counts");
        for s in Species::ALL {
            assert_eq!(
                world.truth(s, &[bed]).total,
                want[s.index()] as u32,
                "{name} bed {bed} {s}"
            );
        }
    }
}

#[test]
fn scenario_plants_stand_where_the_figures_put_them() {
    let plants = common::records("plants.toml", "plant");
    assert_eq!(plants.len(), 329);
    for row in plants {
        let name = common::text(&row, "scenario");
        let world = World::scenario(name).unwrap();
        let bed = BedId::new(common::num(&row, "bed") as i64).unwrap();
        let slot = common::num(&row, "slot") as usize;
        let plant = world
            .plants
            .iter()
            .find(|p| p.bed == bed && p.slot == slot)
            .unwrap();
        assert_eq!(plant.model, common::text(&row, "model"));
        let t = plant.world_from_model.translation.vector;
        for (k, want) in common::nums(&row, "position").into_iter().enumerate() {
            assert!((t[k] - want).abs() < 1e-9, "{name} bed {bed} slot {slot}");
        }
        let yaw = plant.world_from_model.rotation.euler_angles().2;
        assert!((yaw - common::num(&row, "yaw")).abs() < 1e-9);
    }
    // No plant stands in a world that the figures do not place.
    let placed: usize = PlantConfig::builtin_names()
        .iter()
        .map(|n| World::scenario(n).unwrap().plants.len())
        .sum();
    assert_eq!(placed, 329);
}

#[test]
fn random_configurations_are_like_the_organisers_and_deterministic() {
    let lib = PlantLibrary::icuas24().unwrap();
    let mut empty_beds = 0;
    for seed in 0..50 {
        let c = PlantConfig::random(seed, &lib);
        assert!(
            (30..=60).contains(&c.plants.len()),
            "seed {seed}: {} plants",
            c.plants.len()
        );
        assert_eq!(c, PlantConfig::random(seed, &lib));
        let mut slots: Vec<_> = c.plants.iter().map(|p| (p.bed, p.slot)).collect();
        slots.dedup();
        assert_eq!(slots.len(), c.plants.len(), "one plant per slot");
        assert!(
            c.plants
                .iter()
                .all(|p| p.texture < TEXTURE_VARIANTS && p.yaw.abs() > 1.57)
        );
        empty_beds += BedId::all()
            .filter(|b| c.plants.iter().all(|p| p.bed != *b))
            .count();
    }
    assert!(
        empty_beds > 50,
        "whole beds are sometimes empty ({empty_beds} over 50 seeds)"
    );
    assert_ne!(PlantConfig::random(1, &lib), PlantConfig::random(2, &lib));
}

#[test]
fn procedural_plants_have_0_to_5_non_overlapping_fruit() {
    let mut touching = 0;
    let mut coincident = 0;
    let mut per_count = [0usize; 6];
    for seed in 0..40 {
        let c = PlantConfig::procedural(seed);
        assert_eq!(c, PlantConfig::procedural(seed));
        for p in &c.plants {
            let m = &p.model;
            let n = m.fruit_count();
            per_count[n] += 1;
            for (i, a) in m.fruits.iter().enumerate() {
                assert!(
                    a.center.x.abs() + a.semi_axes.x <= 0.5
                        && a.center.z.abs() + a.semi_axes.z <= 0.5
                );
                for b in &m.fruits[i + 1..] {
                    let dx = (a.center.x - b.center.x) / (a.semi_axes.x + b.semi_axes.x);
                    let dz = (a.center.z - b.center.z) / (a.semi_axes.z + b.semi_axes.z);
                    let r = dx * dx + dz * dz;
                    if a.id == b.id {
                        coincident += 1;
                        assert!(r < 1e-12 && a.side != b.side);
                    } else {
                        assert!(r >= 1.0 - 1e-6, "overlap in seed {seed}");
                        touching += usize::from(r < 1.0 + 1e-6);
                    }
                }
            }
        }
        // The truth counts physical fruits.
        let w = World::new(fruitcount_sim::Greenhouse::icuas24().unwrap(), c.clone());
        let total: u32 = Species::ALL
            .iter()
            .map(|s| w.truth(*s, &BedId::all().collect::<Vec<_>>()).total)
            .sum();
        assert_eq!(
            total as usize,
            c.plants
                .iter()
                .map(|p| p.model.fruit_count())
                .sum::<usize>()
        );
    }
    assert!(
        per_count.iter().all(|c| *c > 0),
        "every count 0..=5 occurs: {per_count:?}"
    );
    assert!(
        touching > 10 && coincident > 5,
        "touching {touching}, coincident {coincident}"
    );
}

#[test]
fn bad_scenarios_are_clear_errors() {
    let lib = PlantLibrary::icuas24().unwrap();
    let e = PlantConfig::load("eval_9", &lib).unwrap_err().to_string();
    assert!(
        e.contains("unknown scenario `eval_9`") && e.contains("eval_1"),
        "{e}"
    );
    let bad = |text: &str| {
        PlantConfig::from_toml_str(text, "s.toml", &lib)
            .unwrap_err()
            .to_string()
    };
    let e = bad("[[plant]]\nbed = 28\nslot = 0\nmodel = \"tomato_1\"\nyaw = 0.0\n");
    assert!(e.contains("bed 28 does not exist"), "{e}");
    let e = bad("[[plant]]\nbed = 2\nslot = 3\nmodel = \"tomato_1\"\nyaw = 0.0\n");
    assert!(e.contains("slot 3 does not exist"), "{e}");
    let e = bad("[[plant]]\nbed = 2\nslot = 0\nmodel = \"apple_1\"\nyaw = 0.0\n");
    assert!(e.contains("unknown plant model `apple_1`"), "{e}");
    let twice = "[[plant]]\nbed = 2\nslot = 0\nmodel = \"tomato_1\"\nyaw = 0.0\n";
    let e = bad(&format!("{twice}{twice}"));
    assert!(e.contains("holds two plants"), "{e}");
    let e = bad("[mission]\nplant = \"Apple\"\nbeds = [1]\n");
    assert!(e.contains("unknown fruit `Apple`"), "{e}");
    let e = bad("this is = not toml [");
    assert!(e.starts_with("s.toml is not valid"), "{e}");
    let e = bad("[[plant]]\nbed = 2\nslot = 0\nmodel = \"tomato_1\"\nyaw = 0.0\ncolour = 3\n");
    assert!(e.contains("unknown field"), "{e}");
}

#[test]
fn scenario_files_may_define_their_own_models() {
    let lib = PlantLibrary::icuas24().unwrap();
    let text = r#"
name = "custom"
[[model]]
name = "big_tomato"
species = "tomato"
[[model.fruit]]
id = 1
side = "both"
center = [0.0, 0.0, 0.0]
semi_axes = [0.15, 0.15, 0.15]
[[plant]]
bed = 5
slot = 1
model = "big_tomato"
yaw = 1.5707
"#;
    let c = PlantConfig::from_toml_str(text, "custom.toml", &lib).unwrap();
    let w = World::new(fruitcount_sim::Greenhouse::icuas24().unwrap(), c);
    assert_eq!(w.truth(Species::Tomato, &[BedId::new(5).unwrap()]).total, 1);
    assert_eq!(w.config.name, "custom");
}
