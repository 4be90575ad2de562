//! The three fruit species of the competition.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// A fruit species.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Species {
    /// Red sphere, 0.20 m.
    Tomato,
    /// Yellow, about 0.16 x 0.19 x 0.20 m.
    Pepper,
    /// Purple, about 0.13 x 0.13 x 0.275 m, protruding 1.5 cm from the slab.
    Eggplant,
}

impl Species {
    /// All species, in the competition's order.
    pub const ALL: [Species; 3] = [Species::Tomato, Species::Pepper, Species::Eggplant];

    /// The lowercase name (`tomato`).
    pub fn name(self) -> &'static str {
        match self {
            Species::Tomato => "tomato",
            Species::Pepper => "pepper",
            Species::Eggplant => "eggplant",
        }
    }

    /// The capitalised name used in mission strings (`Tomato`).
    pub fn mission_name(self) -> &'static str {
        match self {
            Species::Tomato => "Tomato",
            Species::Pepper => "Pepper",
            Species::Eggplant => "Eggplant",
        }
    }

    /// Index 0..3 in [`Species::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }
}

impl fmt::Display for Species {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The error of parsing a species name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown fruit `{0}`: expected tomato, pepper or eggplant")]
pub struct UnknownSpecies(pub String);

impl FromStr for Species {
    type Err = UnknownSpecies;

    /// Accepts the names in any letter case (`tomato`, `Tomato`, `TOMATO`).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "tomato" => Ok(Species::Tomato),
            "pepper" => Ok(Species::Pepper),
            "eggplant" => Ok(Species::Eggplant),
            _ => Err(UnknownSpecies(s.to_string())),
        }
    }
}
