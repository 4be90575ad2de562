//! fruitcount: counts fruit on greenhouse plant beds from a UAV with an RGB-D camera.
//!
//! The root package composes the leaf crates — [`sim`] (the ICUAS 2024 greenhouse and its
//! camera), [`vision`] (the fruit detector) and [`planner`] (routes and trajectories) — into
//! views and missions; the `fruitcount` command line and the Python package are thin shells
//! over it.

pub mod bound;
pub mod cameras;
pub mod coco;
pub mod count;
pub mod error;
pub mod eval;
pub mod figure;
pub mod fusion;
pub mod io;
pub mod mission;
pub mod node;
pub mod plan;
pub mod recording;
pub mod replay;
pub mod request;
pub mod robustness;
pub mod score;
pub mod serve;
pub mod settings;
pub mod view;

pub use error::{Error, ErrorKind, Result, to_json};
pub use fruitcount_planner as planner;
pub use fruitcount_ros as ros;
pub use fruitcount_sim as sim;
pub use fruitcount_vision as vision;
