//! Plant configurations: which plant model stands in which slot of which bed, with which yaw.
//!
//! Three sources:
//! - the seven ICUAS 2024 scenarios (`eval_1`..`eval_6` and `default`, the organisers'
//!   session), built in from `data/scenarios/*.toml`, or any file of that format;
//! - [`PlantConfig::organisers`]: a seeded world like the organisers' evaluation worlds, for a
//!   mission (see [`crate::organisers`]);
//! - [`PlantConfig::random`]: a seeded uniform configuration (30-60 plants in random slots,
//!   each a uniformly random one of the 22 models, so some slots and beds stay empty);
//! - [`PlantConfig::procedural`]: the same slots, but every plant gets 0-5 random fruit of one
//!   species (random positions, sides and sizes within the species' range; touching pairs and
//!   coincident opposite halves occur), to test generalisation beyond the 22 fixed models.

use crate::error::{Result, SimError};
use crate::greenhouse::{BED_COUNT, BedId};
use crate::plant::{FruitBody, PlantLibrary, PlantModel, Side};
use crate::species::Species;
use nalgebra::Vector3;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The yaw the organisers spawned plants with (+-1.5707 rad: the +y face looks to -x / +x).
#[allow(clippy::approx_constant)] // the organisers wrote 1.5707, not pi / 2
pub const ICUAS_YAW: f64 = 1.5707;

/// The number of procedural leaf textures the renderer draws plants with.
pub const TEXTURE_VARIANTS: u32 = 6;

/// The built-in scenarios: name and file text.
pub const BUILTIN_SCENARIOS: [(&str, &str); 7] = [
    (
        "eval_1",
        include_str!("../../../data/scenarios/eval_1.toml"),
    ),
    (
        "eval_2",
        include_str!("../../../data/scenarios/eval_2.toml"),
    ),
    (
        "eval_3",
        include_str!("../../../data/scenarios/eval_3.toml"),
    ),
    (
        "eval_4",
        include_str!("../../../data/scenarios/eval_4.toml"),
    ),
    (
        "eval_5",
        include_str!("../../../data/scenarios/eval_5.toml"),
    ),
    (
        "eval_6",
        include_str!("../../../data/scenarios/eval_6.toml"),
    ),
    (
        "default",
        include_str!("../../../data/scenarios/default.toml"),
    ),
];

/// One plant standing in a slot.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Placement {
    /// The bed.
    pub bed: BedId,
    /// The slot, 0..3 by ascending y.
    pub slot: usize,
    /// Rotation about z in radians; +pi/2 turns the model's +y face towards world -x.
    pub yaw: f64,
    /// The model (copied from the library, or generated).
    pub model: PlantModel,
    /// Which leaf texture the renderer draws it with, 0..[`TEXTURE_VARIANTS`].
    pub texture: u32,
}

/// The mission a scenario file names.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ScenarioMission {
    /// The species to count.
    pub plant: Species,
    /// The beds to visit, ascending.
    pub beds: Vec<BedId>,
}

/// A plant configuration of the greenhouse.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlantConfig {
    /// A name for reports (`eval_4`, `organisers:7`, `uniform:7`, `procedural:7`).
    pub name: String,
    /// The plants.
    pub plants: Vec<Placement>,
    /// The mission given with the scenario, if any.
    pub mission: Option<ScenarioMission>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ScenarioFile {
    name: Option<String>,
    mission: Option<MissionFile>,
    #[serde(default, rename = "plant")]
    plants: Vec<PlantFile>,
    /// Extra models defined in the file itself.
    #[serde(default, rename = "model")]
    models: Vec<PlantModel>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MissionFile {
    plant: String,
    beds: Vec<i64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PlantFile {
    bed: i64,
    slot: i64,
    model: String,
    yaw: f64,
    texture: Option<u32>,
}

impl PlantConfig {
    /// The names of the built-in scenarios.
    pub fn builtin_names() -> Vec<&'static str> {
        BUILTIN_SCENARIOS.iter().map(|(n, _)| *n).collect()
    }

    /// A built-in scenario by name, or else a scenario file by path.
    ///
    /// # Errors
    /// [`SimError::UnknownScenario`] if it is neither; the errors of
    /// [`PlantConfig::from_toml_str`] for a file that is not valid.
    pub fn load(name_or_path: &str, library: &PlantLibrary) -> Result<Self> {
        if let Some((name, text)) = BUILTIN_SCENARIOS.iter().find(|(n, _)| *n == name_or_path) {
            return Self::from_toml_str(text, name, library);
        }
        let path = Path::new(name_or_path);
        if path.is_file() {
            let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
                path: path.to_path_buf(),
                source,
            })?;
            return Self::from_toml_str(&text, name_or_path, library);
        }
        Err(SimError::UnknownScenario {
            name: name_or_path.to_string(),
            known: Self::builtin_names().join(", "),
        })
    }

    /// Parses a scenario file's text; `what` names it in errors and is the default name.
    ///
    /// # Errors
    /// [`SimError::Parse`] for malformed TOML; [`SimError::BadBed`],
    /// [`SimError::UnknownModel`] or [`SimError::Invalid`] for a bed, slot, model, yaw or
    /// mission that does not exist, and for two plants in one slot.
    pub fn from_toml_str(text: &str, what: &str, library: &PlantLibrary) -> Result<Self> {
        let file: ScenarioFile =
            toml::from_str(text).map_err(|e| SimError::toml(what, text, &e))?;
        let mut lib = library.clone();
        for m in file.models {
            m.validate(what)?;
            if lib.get(&m.name).is_ok() {
                return Err(SimError::invalid(
                    what,
                    format!("model `{}` is already defined", m.name),
                ));
            }
            lib.models.push(m);
        }
        let unknown_model = |e: SimError| SimError::invalid(what, e.to_string());
        let mut plants = Vec::with_capacity(file.plants.len());
        for p in file.plants {
            let bed = BedId::new(p.bed).map_err(|e| SimError::invalid(what, e.to_string()))?;
            if !(0..3).contains(&p.slot) {
                return Err(SimError::invalid(
                    what,
                    format!(
                        "bed {bed}: slot {} does not exist (slots are 0, 1, 2)",
                        p.slot
                    ),
                ));
            }
            if !p.yaw.is_finite() {
                return Err(SimError::invalid(
                    what,
                    format!("bed {bed}: yaw is not finite"),
                ));
            }
            let slot = p.slot as usize;
            plants.push(Placement {
                bed,
                slot,
                yaw: p.yaw,
                model: lib.get(&p.model).map_err(unknown_model)?.clone(),
                texture: p.texture.unwrap_or_else(|| default_texture(bed, slot)) % TEXTURE_VARIANTS,
            });
        }
        let mission = match file.mission {
            None => None,
            Some(m) => {
                let plant: Species =
                    m.plant
                        .parse()
                        .map_err(|e: crate::species::UnknownSpecies| {
                            SimError::invalid(what, e.to_string())
                        })?;
                let mut beds = m
                    .beds
                    .into_iter()
                    .map(|b| {
                        BedId::new(b).map_err(|e| SimError::invalid(what, format!("mission: {e}")))
                    })
                    .collect::<Result<Vec<_>>>()?;
                beds.sort_unstable();
                beds.dedup();
                Some(ScenarioMission { plant, beds })
            }
        };
        let config = PlantConfig {
            name: file.name.unwrap_or_else(|| what.to_string()),
            plants,
            mission,
        };
        config.check_slots(what)?;
        Ok(config)
    }

    fn check_slots(&self, what: &str) -> Result<()> {
        let mut used = [false; BED_COUNT * 3];
        for p in &self.plants {
            let k = p.bed.index() * 3 + p.slot;
            if used[k] {
                return Err(SimError::invalid(
                    what,
                    format!("bed {} slot {} holds two plants", p.bed, p.slot),
                ));
            }
            used[k] = true;
        }
        Ok(())
    }

    /// A seeded uniform configuration: 30-60 plants, each in a distinct random slot, each a
    /// uniformly random model of the library (the empty `plant` included), each turned to a
    /// random side. Unlike the organisers' worlds ([`PlantConfig::organisers`]) it knows no
    /// mission, so a mission's beds often hold none of its species.
    pub fn random(seed: u64, library: &PlantLibrary) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let slots = random_slots(&mut rng);
        let plants = slots
            .into_iter()
            .map(|(bed, slot)| {
                let model = library.models[rng.random_range(0..library.models.len())].clone();
                Placement {
                    bed,
                    slot,
                    yaw: random_yaw(&mut rng),
                    model,
                    texture: rng.random_range(0..TEXTURE_VARIANTS),
                }
            })
            .collect();
        PlantConfig {
            name: format!("uniform:{seed}"),
            plants,
            mission: None,
        }
    }

    /// A seeded configuration of procedurally generated plants: the slots as in
    /// [`PlantConfig::random`], each plant with 0-5 fruit of one random species.
    pub fn procedural(seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x7072_6f63_6564_7572);
        let slots = random_slots(&mut rng);
        let plants = slots
            .into_iter()
            .map(|(bed, slot)| Placement {
                bed,
                slot,
                yaw: random_yaw(&mut rng),
                model: procedural_model(&mut rng),
                texture: rng.random_range(0..TEXTURE_VARIANTS),
            })
            .collect();
        PlantConfig {
            name: format!("procedural:{seed}"),
            plants,
            mission: None,
        }
    }

    /// The plant in a slot, if any.
    pub fn plant_at(&self, bed: BedId, slot: usize) -> Option<&Placement> {
        self.plants.iter().find(|p| p.bed == bed && p.slot == slot)
    }
}

fn default_texture(bed: BedId, slot: usize) -> u32 {
    ((bed.index() * 3 + slot) as u32 * 7 + 3) % TEXTURE_VARIANTS
}

fn random_yaw(rng: &mut ChaCha8Rng) -> f64 {
    if rng.random_bool(0.5) {
        ICUAS_YAW
    } else {
        -ICUAS_YAW
    }
}

/// 30-60 distinct slots, sorted by bed and slot.
fn random_slots(rng: &mut ChaCha8Rng) -> Vec<(BedId, usize)> {
    let n = rng.random_range(30..=60);
    let mut all: Vec<(BedId, usize)> = BedId::all()
        .flat_map(|b| (0..3).map(move |s| (b, s)))
        .collect();
    all.shuffle(rng);
    all.truncate(n);
    all.sort_unstable();
    all
}

/// Nominal semi-axes of a full body of each species (from the ICUAS models).
pub fn nominal_semi_axes(species: Species) -> Vector3<f64> {
    match species {
        Species::Tomato => Vector3::new(0.1, 0.1, 0.1),
        Species::Pepper => Vector3::new(0.0784, 0.0963, 0.1014),
        Species::Eggplant => Vector3::new(0.0683, 0.0651, 0.1376),
    }
}

/// A random plant: one species, 0-5 fruit with random sides, positions and sizes (scale
/// 0.85-1.1 of the nominal), never overlapping in the slab plane; some pairs touch and some
/// are coincident halves on opposite faces (one fruit, as eggplant_2's).
fn procedural_model(rng: &mut ChaCha8Rng) -> PlantModel {
    let species = Species::ALL[rng.random_range(0..3)];
    let n = rng.random_range(0..=5u32);
    let mut fruits: Vec<FruitBody> = Vec::new();
    let mut next_id = 1;
    'fruit: while next_id <= n {
        let s = rng.random_range(0.85..1.1);
        let semi = nominal_semi_axes(species) * s;
        let (xmax, zmax) = (0.46 - semi.x, 0.46 - semi.z);
        let side = match rng.random_range(0..3) {
            0 => Side::Both,
            1 => Side::PlusY,
            _ => Side::MinusY,
        };
        for _attempt in 0..64 {
            let (x, z) = if !fruits.is_empty() && rng.random_bool(0.3) {
                // Touching an existing fruit: on the boundary of the Minkowski sum of the two
                // (similar, coaxial) ellipses in the slab plane.
                let o = fruits[rng.random_range(0..fruits.len())];
                let a = rng.random_range(0.0..std::f64::consts::TAU);
                (
                    o.center.x + (o.semi_axes.x + semi.x) * a.cos(),
                    o.center.z + (o.semi_axes.z + semi.z) * a.sin(),
                )
            } else {
                (rng.random_range(-xmax..xmax), rng.random_range(-zmax..zmax))
            };
            if x.abs() > xmax || z.abs() > zmax {
                continue;
            }
            let clear = fruits.iter().all(|o| {
                let dx = (x - o.center.x) / (o.semi_axes.x + semi.x);
                let dz = (z - o.center.z) / (o.semi_axes.z + semi.z);
                dx * dx + dz * dz >= 1.0 - 1e-9
            });
            if !clear {
                continue;
            }
            let body = FruitBody {
                id: next_id,
                side,
                center: Vector3::new(x, 0.0, z),
                semi_axes: semi,
            };
            fruits.push(body);
            if side != Side::Both && rng.random_bool(0.15) {
                // The opposite half at the same place: the same physical fruit.
                let other = if side == Side::PlusY {
                    Side::MinusY
                } else {
                    Side::PlusY
                };
                fruits.push(FruitBody {
                    side: other,
                    ..body
                });
            }
            next_id += 1;
            continue 'fruit;
        }
        break; // no room left on this plant
    }
    PlantModel {
        name: "procedural".into(),
        species: if fruits.is_empty() {
            None
        } else {
            Some(species)
        },
        fruits,
    }
}
