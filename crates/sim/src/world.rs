//! The world: the greenhouse with a plant configuration standing in it, every plant placed
//! and every physical fruit located in world coordinates, and the ground truth of counts.
//!
//! Counting rule (the organisers'): a fruit seen from both sides counts once, and two halves
//! on opposite faces that the model marks as one fruit (a shared id) count once. So the true
//! count of a bed is the number of distinct (plant, fruit id) pairs of the species.

use crate::config::PlantConfig;
use crate::error::Result;
use crate::greenhouse::{BED_COUNT, BedId, Greenhouse};
use crate::plant::{PlantLibrary, Side};
use crate::species::Species;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use serde::Serialize;

/// A plant placed in the world.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldPlant {
    /// The bed.
    pub bed: BedId,
    /// The slot, 0..3.
    pub slot: usize,
    /// The model's name.
    pub model: String,
    /// The model's species (`None`: no fruit).
    pub species: Option<Species>,
    /// Model frame to world frame.
    pub world_from_model: Isometry3<f64>,
    /// The leaf texture variant.
    pub texture: u32,
}

impl WorldPlant {
    /// The world direction of the model's +y face normal.
    pub fn plus_y_normal(&self) -> Vector3<f64> {
        self.world_from_model.rotation * Vector3::y()
    }
}

/// One body of a fruit, in world coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorldBody {
    /// The ellipsoid centre (for a half, a point of its flat face).
    pub center: Point3<f64>,
    /// Model axes to world axes (the plant's rotation).
    pub rotation: UnitQuaternion<f64>,
    /// Semi-axes along the model's x, y, z.
    pub semi_axes: Vector3<f64>,
    /// The visible side in the model frame.
    pub side: Side,
}

/// A physical fruit.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldFruit {
    /// The index in [`World::fruits`]; the fruit's id in renders and truth files.
    pub index: u32,
    /// The species.
    pub species: Species,
    /// The bed.
    pub bed: BedId,
    /// The slot of its plant.
    pub slot: usize,
    /// The plant's index in [`World::plants`].
    pub plant: usize,
    /// Its id within the plant model.
    pub model_fruit_id: u32,
    /// Its bodies (two for a pair of coincident halves).
    pub bodies: Vec<WorldBody>,
    /// The centre of its bodies.
    pub position: Point3<f64>,
}

/// True counts of a mission.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Truth {
    /// The species counted.
    pub species: Species,
    /// The beds, ascending, with their counts.
    pub per_bed: Vec<(BedId, u32)>,
    /// The sum.
    pub total: u32,
}

/// The greenhouse and its plants.
#[derive(Debug, Clone)]
pub struct World {
    /// The static greenhouse.
    pub greenhouse: Greenhouse,
    /// The configuration it was built from.
    pub config: PlantConfig,
    /// Every placed plant.
    pub plants: Vec<WorldPlant>,
    /// Every physical fruit.
    pub fruits: Vec<WorldFruit>,
}

impl World {
    /// Places a configuration in a greenhouse.
    pub fn new(greenhouse: Greenhouse, config: PlantConfig) -> Self {
        let mut plants = Vec::with_capacity(config.plants.len());
        let mut fruits: Vec<WorldFruit> = Vec::new();
        for p in &config.plants {
            let center = greenhouse.bed(p.bed).slots[p.slot];
            let rotation = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), p.yaw);
            let world_from_model =
                Isometry3::from_parts(Translation3::from(center.coords), rotation);
            let plant_index = plants.len();
            plants.push(WorldPlant {
                bed: p.bed,
                slot: p.slot,
                model: p.model.name.clone(),
                species: p.model.species,
                world_from_model,
                texture: p.texture,
            });
            let Some(species) = p.model.species else {
                continue;
            };
            let first = fruits.len();
            for body in &p.model.fruits {
                let wb = WorldBody {
                    center: world_from_model * Point3::from(body.center),
                    rotation,
                    semi_axes: body.semi_axes,
                    side: body.side,
                };
                if let Some(f) = fruits[first..]
                    .iter_mut()
                    .find(|f| f.model_fruit_id == body.id)
                {
                    f.bodies.push(wb);
                } else {
                    fruits.push(WorldFruit {
                        index: fruits.len() as u32,
                        species,
                        bed: p.bed,
                        slot: p.slot,
                        plant: plant_index,
                        model_fruit_id: body.id,
                        bodies: vec![wb],
                        position: wb.center,
                    });
                }
            }
            for f in &mut fruits[first..] {
                let sum = f
                    .bodies
                    .iter()
                    .fold(Vector3::zeros(), |acc, b| acc + b.center.coords);
                f.position = Point3::from(sum / f.bodies.len() as f64);
            }
        }
        World {
            greenhouse,
            config,
            plants,
            fruits,
        }
    }

    /// The ICUAS 2024 greenhouse with a built-in scenario or a scenario file.
    ///
    /// # Errors
    /// Those of [`PlantConfig::load`].
    pub fn scenario(name_or_path: &str) -> Result<Self> {
        let library = PlantLibrary::icuas24()?;
        Ok(Self::new(
            Greenhouse::icuas24()?,
            PlantConfig::load(name_or_path, &library)?,
        ))
    }

    /// The ICUAS 2024 greenhouse with a seeded uniform configuration of the 22 models
    /// ([`PlantConfig::random`]).
    ///
    /// # Errors
    /// Only if the built-in data were broken.
    pub fn random(seed: u64) -> Result<Self> {
        let library = PlantLibrary::icuas24()?;
        Ok(Self::new(
            Greenhouse::icuas24()?,
            PlantConfig::random(seed, &library),
        ))
    }

    /// The ICUAS 2024 greenhouse with a seeded world like the organisers' for `mission` (one
    /// drawn too when `None`; see [`crate::organisers`]).
    ///
    /// # Errors
    /// [`SimError::Invalid`](crate::SimError::Invalid) for generator settings out of range.
    pub fn organisers(
        seed: u64,
        mission: Option<&crate::config::ScenarioMission>,
        settings: &crate::organisers::OrganisersWorlds,
    ) -> Result<Self> {
        let library = PlantLibrary::icuas24()?;
        Ok(Self::new(
            Greenhouse::icuas24()?,
            PlantConfig::organisers(seed, mission, settings, &library)?,
        ))
    }

    /// The ICUAS 2024 greenhouse with seeded procedural plants.
    ///
    /// # Errors
    /// Only if the built-in data were broken.
    pub fn procedural(seed: u64) -> Result<Self> {
        Ok(Self::new(
            Greenhouse::icuas24()?,
            PlantConfig::procedural(seed),
        ))
    }

    /// True counts per species of every bed, `[bed index][species index]`.
    pub fn bed_counts(&self) -> [[u32; 3]; BED_COUNT] {
        let mut counts = [[0u32; 3]; BED_COUNT];
        for f in &self.fruits {
            counts[f.bed.index()][f.species.index()] += 1;
        }
        counts
    }

    /// The true count of a mission: `species` on the given beds.
    pub fn truth(&self, species: Species, beds: &[BedId]) -> Truth {
        let counts = self.bed_counts();
        let mut beds = beds.to_vec();
        beds.sort_unstable();
        beds.dedup();
        let per_bed: Vec<(BedId, u32)> = beds
            .iter()
            .map(|b| (*b, counts[b.index()][species.index()]))
            .collect();
        Truth {
            species,
            total: per_bed.iter().map(|(_, c)| c).sum(),
            per_bed,
        }
    }
}
