//! Plant models: a 1 x 0.1 x 1 m slab with up to five fruit bodies, and the library of the 22
//! ICUAS 2024 models (`data/plant_models.toml`).
//!
//! Model frame: x along the plant width, y the slab normal (faces at y = +-0.05), z up, the
//! slab centred at the origin. A fruit body is an ellipsoid; a half body keeps only the part
//! on its visible side of the plane `y = center.y`.

use crate::error::{Result, SimError};
use crate::species::Species;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// The built-in library, `data/plant_models.toml`.
pub const PLANT_MODELS_TOML: &str = include_str!("../../../data/plant_models.toml");

/// Which face of the slab a fruit body shows on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Side {
    /// A full body through the slab, seen from both faces.
    #[serde(rename = "both")]
    Both,
    /// The half on the model's +y face.
    #[serde(rename = "+y")]
    PlusY,
    /// The half on the model's -y face.
    #[serde(rename = "-y")]
    MinusY,
}

impl Side {
    /// Whether a body on this side shows on the face with normal sign `face` (+1 or -1).
    pub fn shows_on(self, face: f64) -> bool {
        match self {
            Side::Both => true,
            Side::PlusY => face > 0.0,
            Side::MinusY => face < 0.0,
        }
    }
}

/// One fruit body of a model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FruitBody {
    /// The physical fruit this body belongs to (bodies sharing an id count once).
    pub id: u32,
    /// The visible side.
    pub side: Side,
    /// The ellipsoid centre in the model frame (for a half, a point of its flat face).
    pub center: Vector3<f64>,
    /// The ellipsoid semi-axes along model x, y, z.
    pub semi_axes: Vector3<f64>,
}

/// A plant model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantModel {
    /// The name (`tomato_3`, `plant`, `procedural`).
    pub name: String,
    /// The species of its fruit; `None` for a plant without fruit.
    #[serde(default)]
    pub species: Option<Species>,
    /// The fruit bodies.
    #[serde(default, rename = "fruit")]
    pub fruits: Vec<FruitBody>,
}

impl PlantModel {
    /// The number of distinct physical fruits (the count the competition's rule gives).
    pub fn fruit_count(&self) -> usize {
        let mut ids: Vec<u32> = self.fruits.iter().map(|f| f.id).collect();
        ids.sort_unstable();
        ids.dedup();
        ids.len()
    }

    /// The number of distinct fruits visible from the face with normal sign `face`.
    pub fn fruit_count_seen_from(&self, face: f64) -> usize {
        let mut ids: Vec<u32> = self
            .fruits
            .iter()
            .filter(|f| f.side.shows_on(face))
            .map(|f| f.id)
            .collect();
        ids.sort_unstable();
        ids.dedup();
        ids.len()
    }

    /// Checks the model: fruit need a species and positive bodies on the slab.
    pub(crate) fn validate(&self, what: &str) -> Result<()> {
        let err = |m: String| SimError::invalid(what, format!("model `{}`: {m}", self.name));
        if !self.fruits.is_empty() && self.species.is_none() {
            return Err(err("has fruit but no species".into()));
        }
        for f in &self.fruits {
            if !f.semi_axes.iter().all(|a| *a > 0.0 && a.is_finite()) {
                return Err(err(format!(
                    "fruit {} has a semi-axis that is not positive",
                    f.id
                )));
            }
            if !f.center.iter().all(|c| c.abs() <= 0.5) {
                return Err(err(format!("fruit {} lies outside the 1 m slab", f.id)));
            }
        }
        Ok(())
    }
}

/// The plant-model library.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlantLibrary {
    /// The models, in file order.
    #[serde(rename = "model")]
    pub models: Vec<PlantModel>,
}

impl PlantLibrary {
    /// The 22 ICUAS 2024 models.
    ///
    /// # Errors
    /// Only if the built-in data were broken, which the tests rule out.
    pub fn icuas24() -> Result<Self> {
        Self::from_toml_str(PLANT_MODELS_TOML, "data/plant_models.toml")
    }

    /// Parses a library file's text; `what` names it in errors.
    ///
    /// # Errors
    /// [`SimError::Parse`] for malformed TOML, [`SimError::Invalid`] for duplicate names,
    /// fruit without a species, or bodies that are not positive or lie off the slab.
    pub fn from_toml_str(text: &str, what: &str) -> Result<Self> {
        let lib: PlantLibrary = toml::from_str(text).map_err(|e| SimError::toml(what, text, &e))?;
        for (i, m) in lib.models.iter().enumerate() {
            m.validate(what)?;
            if lib.models[..i].iter().any(|o| o.name == m.name) {
                return Err(SimError::invalid(
                    what,
                    format!("model `{}` appears twice", m.name),
                ));
            }
        }
        Ok(lib)
    }

    /// The model with this name.
    ///
    /// # Errors
    /// [`SimError::UnknownModel`].
    pub fn get(&self, name: &str) -> Result<&PlantModel> {
        self.models
            .iter()
            .find(|m| m.name == name)
            .ok_or_else(|| SimError::UnknownModel {
                name: name.to_string(),
            })
    }
}
