//! Worlds like the organisers': a plant-configuration generator fitted to the six ICUAS 2024
//! evaluation scenarios and the default session, which takes the mission as its input, as the
//! organisers' generator did.
//!
//! # What the seven worlds show
//!
//! Measured from `data/scenarios/*.toml` (the organisers' files; 56 mission beds and 133 other
//! beds in all, 329 plants); `tests/organisers.rs` measures them again and compares them with
//! 1 000 generated worlds.
//!
//! | statistic | the seven worlds | how the generator draws it |
//! |---|---|---|
//! | plants on a mission bed | never 0; 1, 2, 3 on 9, 23, 24 of 56 | [`OrganisersWorlds::mission_bed_plants`] |
//! | plants on another bed | 0, 1, 2, 3 on 43, 17, 34, 39 of 133 | [`OrganisersWorlds::other_bed_plants`] |
//! | the mission's species among the plants of a mission bed | 90 of 127 (0.71) | [`OrganisersWorlds::mission_species_on_mission_beds`] |
//! | … of another bed | 22 of 202 (0.11) | [`OrganisersWorlds::mission_species_elsewhere`] |
//! | the fruitless `plant` among all plants | 45 of 329 (0.14) | [`OrganisersWorlds::fruitless_share`] |
//! | models of a species a world uses | 3, 4, 5 in 3, 6, 12 of 21 | [`OrganisersWorlds::models_per_species`] |
//! | which models | `_3`..`_7` in the six evaluation worlds, `_1`..`_4` in the session | [`OrganisersWorlds::model_numbers`] |
//! | plants turned to yaw +1.5707 | 171 of 329 (0.52) | [`OrganisersWorlds::plus_yaw_share`] |
//! | mission beds | 6–9 | [`OrganisersWorlds::mission_beds`] (only when no mission is given) |
//!
//! The consequences, per world: 33–60 plants (mean 47), 12–16 distinct models (mean 14.3),
//! 1.1–2.1 plants of the mission's species per mission bed, 0–0.3 per other bed, 2–8 empty
//! beds, and no empty mission bed.
//!
//! # How it works
//!
//! 1. Each species gets its set of models: a count drawn from `models_per_species`, then that
//!    many distinct numbers within `model_numbers`.
//! 2. Each bed gets its number of plants (mission beds from `mission_bed_plants`, the others
//!    from `other_bed_plants`) in that many distinct random slots.
//! 3. Each plant is the fruitless `plant` with `fruitless_share`, else of the mission's species
//!    with the bed's share of it, else of one of the other two species; its model is a random
//!    one of that species' set; its yaw is +1.5707 with `plus_yaw_share`.
//!
//! ```
//! use fruitcount_sim::{BedId, OrganisersWorlds, PlantConfig, PlantLibrary, ScenarioMission, Species};
//! let library = PlantLibrary::icuas24()?;
//! let (two, eight) = (BedId::new(2)?, BedId::new(8)?);
//! let mission = ScenarioMission { plant: Species::Tomato, beds: vec![two, eight] };
//! let c = PlantConfig::organisers(7, Some(&mission), &OrganisersWorlds::default(), &library)?;
//! assert!(c.plants.iter().any(|p| p.bed == two)); // a mission bed is never empty
//! assert_eq!(c.mission, Some(mission));
//! let bad = OrganisersWorlds { mission_species_elsewhere: 1.5, ..Default::default() };
//! assert!(bad.validate().is_err());
//! # Ok::<(), fruitcount_sim::SimError>(())
//! ```

use crate::config::{ICUAS_YAW, Placement, PlantConfig, ScenarioMission, TEXTURE_VARIANTS};
use crate::error::{Result, SimError};
use crate::greenhouse::BedId;
use crate::plant::PlantLibrary;
use crate::species::Species;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// The models each species has (`tomato_1`..`tomato_7`).
const MODELS_PER_SPECIES: usize = 7;

/// The settings of the organisers-like generator; the defaults are the fit to the seven
/// worlds (see the module's table). Weights need not sum to 1.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OrganisersWorlds {
    /// Weights of 0, 1, 2 and 3 plants on a mission bed (a bed has 3 slots).
    pub mission_bed_plants: Vec<f64>,
    /// Weights of 0, 1, 2 and 3 plants on any other bed.
    pub other_bed_plants: Vec<f64>,
    /// The share of the mission's species among the plants of a mission bed, 0..=1.
    pub mission_species_on_mission_beds: f64,
    /// The share of the mission's species among the plants of the other beds, 0..=1.
    pub mission_species_elsewhere: f64,
    /// The share of the fruitless `plant` among all plants, 0..=1 (with each of the two
    /// shares above at most 1 in sum).
    pub fruitless_share: f64,
    /// Weights of 1, 2, … models of one species in a world.
    pub models_per_species: Vec<f64>,
    /// The model numbers a world draws from, first and last (`[3, 7]`: `tomato_3`..`tomato_7`).
    pub model_numbers: [u32; 2],
    /// The share of plants turned to yaw +1.5707 (their +y face towards -x), 0..=1.
    pub plus_yaw_share: f64,
    /// The fewest and most mission beds, when the generator draws the mission too.
    pub mission_beds: [u32; 2],
}

impl Default for OrganisersWorlds {
    fn default() -> Self {
        Self {
            mission_bed_plants: vec![0.0, 9.0, 23.0, 24.0],
            other_bed_plants: vec![43.0, 17.0, 34.0, 39.0],
            mission_species_on_mission_beds: 90.0 / 127.0,
            mission_species_elsewhere: 22.0 / 202.0,
            fruitless_share: 45.0 / 329.0,
            models_per_species: vec![0.0, 0.0, 3.0, 6.0, 12.0],
            model_numbers: [3, 7],
            plus_yaw_share: 171.0 / 329.0,
            mission_beds: [6, 9],
        }
    }
}

impl OrganisersWorlds {
    /// Settings from TOML (the fields over the defaults); `what` names the text in errors.
    ///
    /// # Errors
    /// [`SimError::Parse`] for TOML of another shape or an unknown key; [`SimError::Invalid`]
    /// for a value out of range, naming the key.
    pub fn from_toml_str(text: &str, what: &str) -> Result<Self> {
        let s: Self = toml::from_str(text).map_err(|e| SimError::toml(what, text, &e))?;
        s.validate().map_err(|e| match e {
            SimError::Invalid { message, .. } => SimError::invalid(what, message),
            other => other,
        })?;
        Ok(s)
    }

    /// Checks every setting.
    ///
    /// # Errors
    /// [`SimError::Invalid`] naming the setting: a share outside 0..=1, a weight that is
    /// negative or not finite, no weight at all, more plants than a bed's 3 slots, more
    /// models than a species has or than `model_numbers` allows, mission beds outside 1..=27.
    pub fn validate(&self) -> Result<()> {
        let bad = |key: &str, message: String| {
            Err(SimError::invalid(
                "world generator",
                format!("`{key}` {message}"),
            ))
        };
        for (key, v) in [
            (
                "mission_species_on_mission_beds",
                self.mission_species_on_mission_beds,
            ),
            ("mission_species_elsewhere", self.mission_species_elsewhere),
            ("fruitless_share", self.fruitless_share),
            ("plus_yaw_share", self.plus_yaw_share),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return bad(key, format!("is a share: it must be within 0..=1, not {v}"));
            }
        }
        for (key, share) in [
            (
                "mission_species_on_mission_beds",
                self.mission_species_on_mission_beds,
            ),
            ("mission_species_elsewhere", self.mission_species_elsewhere),
        ] {
            if share + self.fruitless_share > 1.0 + 1e-12 {
                return bad(
                    key,
                    format!(
                        "and `fruitless_share` sum to {}: more than all the plants",
                        share + self.fruitless_share
                    ),
                );
            }
        }
        let weights = |key: &str, w: &[f64], most: usize, of: &str| -> Result<()> {
            if let Some(v) = w.iter().find(|v| !(v.is_finite() && **v >= 0.0)) {
                return bad(key, format!("holds {v}: weights must be finite and ≥ 0"));
            }
            if w.len() > most {
                return bad(key, format!("gives {} weights: {of}", w.len()));
            }
            if w.iter().sum::<f64>() <= 0.0 {
                return bad(key, "has no weight above 0".into());
            }
            Ok(())
        };
        weights(
            "mission_bed_plants",
            &self.mission_bed_plants,
            4,
            "a bed has 3 slots, so 0 to 3 plants (4 weights at most)",
        )?;
        weights(
            "other_bed_plants",
            &self.other_bed_plants,
            4,
            "a bed has 3 slots, so 0 to 3 plants (4 weights at most)",
        )?;
        let [first, last] = self.model_numbers;
        if !(1 <= first && first <= last && last as usize <= MODELS_PER_SPECIES) {
            return bad(
                "model_numbers",
                format!(
                    "must be [first, last] within 1..={MODELS_PER_SPECIES}, not [{first}, {last}]"
                ),
            );
        }
        let available = (last - first + 1) as usize;
        weights(
            "models_per_species",
            &self.models_per_species,
            available,
            &format!("a species has {available} models within model_numbers [{first}, {last}]"),
        )?;
        let [lo, hi] = self.mission_beds;
        if !(1 <= lo && lo <= hi && hi <= 27) {
            return bad(
                "mission_beds",
                format!("must be [fewest, most] within 1..=27, not [{lo}, {hi}]"),
            );
        }
        Ok(())
    }
}

/// Index drawn with the given weights (validated: finite, ≥ 0, some > 0).
fn weighted(rng: &mut ChaCha8Rng, w: &[f64]) -> usize {
    let total: f64 = w.iter().sum();
    let mut x = rng.random_range(0.0..total);
    for (i, v) in w.iter().enumerate() {
        if x < *v {
            return i;
        }
        x -= v;
    }
    // Rounding at the top end: the last index with weight.
    w.iter().rposition(|v| *v > 0.0).unwrap_or(0)
}

impl PlantConfig {
    /// A seeded world like the organisers' for `mission` (see [`crate::organisers`]); with no
    /// mission, the generator draws one too (a species, and `mission_beds` random beds), and
    /// the configuration carries it.
    ///
    /// # Errors
    /// [`SimError::Invalid`] for settings that do not validate; [`SimError::UnknownModel`]
    /// only if the library lacks the ICUAS models.
    pub fn organisers(
        seed: u64,
        mission: Option<&ScenarioMission>,
        settings: &OrganisersWorlds,
        library: &PlantLibrary,
    ) -> Result<Self> {
        settings.validate()?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x6f72_6761_6e69_7365);
        let mission = match mission {
            Some(m) => m.clone(),
            None => {
                let plant = Species::ALL[rng.random_range(0..3)];
                let [lo, hi] = settings.mission_beds;
                let n = rng.random_range(lo..=hi) as usize;
                let mut beds: Vec<BedId> = BedId::all().collect();
                beds.shuffle(&mut rng);
                beds.truncate(n);
                beds.sort_unstable();
                ScenarioMission { plant, beds }
            }
        };
        // 1. Each species' models.
        let [first, last] = settings.model_numbers;
        let numbers: Vec<u32> = (first..=last).collect();
        let mut models = Vec::with_capacity(3);
        for species in Species::ALL {
            let k = weighted(&mut rng, &settings.models_per_species) + 1;
            let mut pick = numbers.clone();
            pick.shuffle(&mut rng);
            pick.truncate(k);
            pick.sort_unstable();
            let set = pick
                .into_iter()
                .map(|n| library.get(&format!("{}_{n}", species.name())).cloned())
                .collect::<Result<Vec<_>>>()?;
            models.push(set);
        }
        let fruitless = library.get("plant")?.clone();
        let others: Vec<Species> = Species::ALL
            .into_iter()
            .filter(|s| *s != mission.plant)
            .collect();
        // 2. and 3. Each bed's plants.
        let mut plants = Vec::new();
        for bed in BedId::all() {
            let on_mission = mission.beds.contains(&bed);
            let (counts, share) = if on_mission {
                (
                    &settings.mission_bed_plants,
                    settings.mission_species_on_mission_beds,
                )
            } else {
                (
                    &settings.other_bed_plants,
                    settings.mission_species_elsewhere,
                )
            };
            let n = weighted(&mut rng, counts);
            let mut slots = [0usize, 1, 2];
            slots.shuffle(&mut rng);
            let mut slots = slots[..n].to_vec();
            slots.sort_unstable();
            for slot in slots {
                let x = rng.random_range(0.0..1.0);
                let model = if x < settings.fruitless_share {
                    fruitless.clone()
                } else {
                    let species = if x < settings.fruitless_share + share {
                        mission.plant
                    } else {
                        others[rng.random_range(0..others.len())]
                    };
                    let set = &models[species.index()];
                    set[rng.random_range(0..set.len())].clone()
                };
                let yaw = if rng.random_bool(settings.plus_yaw_share) {
                    ICUAS_YAW
                } else {
                    -ICUAS_YAW
                };
                plants.push(Placement {
                    bed,
                    slot,
                    yaw,
                    model,
                    texture: rng.random_range(0..TEXTURE_VARIANTS),
                });
            }
        }
        Ok(PlantConfig {
            name: format!("organisers:{seed}"),
            plants,
            mission: Some(mission),
        })
    }
}
