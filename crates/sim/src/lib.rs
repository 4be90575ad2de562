//! fruitcount-sim: the ICUAS 2024 competition greenhouse as data, plant configurations and
//! their ground truth, and a fast ray-traced RGB-D camera.
//!
//! - [`Greenhouse`]: beds, trays, posts, pipes, the arena and the start, from
//!   `data/greenhouse.toml`;
//! - [`PlantLibrary`] and [`PlantConfig`]: the 22 plant models and which stands where (the
//!   seven ICUAS scenarios, seeded worlds like the organisers' ([`OrganisersWorlds`]), seeded
//!   uniform and procedural configurations);
//! - [`World`]: both together, with every fruit located and [`World::truth`];
//! - [`Camera`] and [`Renderer`]: 640x480 RGB, depth and per-pixel object ids;
//! - [`Simulator`]: the UAV as a rapier3d rigid body flown by the cascaded [`Controller`]
//!   along a [`Trajectory`], judged by the [`Referee`].

pub mod camera;
pub mod config;
pub mod controller;
pub mod coverage;
pub mod error;
pub mod estimator;
pub mod faults;
pub mod flight;
pub mod geometry;
pub mod greenhouse;
pub mod organisers;
pub mod plant;
pub mod referee;
pub mod render;
pub mod species;
pub mod state;
pub mod world;

pub use camera::{Camera, Intrinsics, UavPose};
pub use config::{Placement, PlantConfig, ScenarioMission};
pub use controller::{Airframe, Controller, Gains, Reference};
pub use error::{Result, SimError};
pub use faults::{FaultEvent, FaultKind, FaultPlan, Faults, FrameFault};
pub use flight::{
    Capture, Disturbance, FlightEvent, FlightLog, FlightParams, Leg, Pilot, Simulator, TraceRow,
    Trajectory, UavState,
};
pub use greenhouse::{BedId, Greenhouse, Obstacle, ObstacleKind};
pub use organisers::OrganisersWorlds;
pub use plant::{FruitBody, PlantLibrary, PlantModel, Side};
pub use referee::{Collision, Referee, RefereeParams, Struck, Verdict, Void};
pub use render::{CameraProfile, Exposure, Frame, Hit, Motion, RenderOptions, Renderer};
pub use species::Species;
pub use world::{Truth, World, WorldFruit};
