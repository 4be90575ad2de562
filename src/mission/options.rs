//! What a mission is configured with.

use crate::fusion::FusionParams;
use crate::view::WorldSource;
use fruitcount_planner::PlanParams;
use fruitcount_sim::camera::ViewParams;
use fruitcount_sim::flight::FlightParams;
use fruitcount_sim::{CameraProfile, Faults};
use fruitcount_vision::Detector;

/// Everything a mission can be configured with.
#[derive(Debug, Clone)]
pub struct MissionOptions {
    /// Where the plants come from.
    pub world: WorldSource,
    /// The seed of the image noise (each frame derives its own from it).
    pub seed: u64,
    /// The flight (airframe, controller, disturbances, referee).
    pub flight: FlightParams,
    /// The detector (its camera is replaced by the world's).
    pub detector: Detector,
    /// The viewpoints.
    pub view: ViewParams,
    /// The planner.
    pub plan: PlanParams,
    /// The fusion of the two sides.
    pub fusion: FusionParams,
    /// The camera's effects on its frames ([`CameraProfile::default`]: the ideal camera) and
    /// its sensor geometry.
    pub camera: CameraProfile,
    /// The faults injected ([`Faults::default`]: none), drawn from `seed`.
    pub faults: Faults,
    /// Keep every rendered frame in [`Mission::frames`](super::Mission::frames) (for recordings).
    pub keep_images: bool,
}

impl MissionOptions {
    /// The defaults in the seeded world like the organisers' (made for the mission flown).
    pub fn seeded(seed: u64) -> Self {
        Self {
            world: WorldSource::organisers(seed),
            seed,
            flight: FlightParams::default(),
            detector: Detector::default(),
            view: ViewParams::default(),
            plan: PlanParams::default(),
            fusion: FusionParams::default(),
            camera: CameraProfile::default(),
            faults: Faults::default(),
            keep_images: false,
        }
    }

    /// The defaults in a scenario (built-in name or file).
    pub fn scenario(name: &str) -> Self {
        Self {
            world: WorldSource::Scenario(name.to_string()),
            ..Self::seeded(0)
        }
    }

    /// What the command line and Python ask for: a scenario if given, else a procedural world
    /// or the world `world` generates (a generator name or file; the organisers-like one when
    /// `None`) of `seed` (by [`WorldSource::from_choices`]'s rules); `seed` also
    /// seeds the image noise and the disturbances (`wind_force_n`, `odometry_position_m`; 0
    /// for none).
    ///
    /// # Errors
    /// [`crate::Error::Usage`]: a scenario with procedural plants or a generator, an unknown
    /// generator.
    pub fn of_choices(
        scenario: Option<&str>,
        procedural: bool,
        world: Option<&str>,
        seed: u64,
        wind_force_n: f64,
        odometry_position_m: f64,
    ) -> crate::Result<Self> {
        let world_seed = scenario.is_none().then_some(seed);
        let mut o = Self {
            world: WorldSource::from_choices(scenario, world_seed, procedural, world)?,
            ..Self::seeded(seed)
        };
        o.flight.disturbance =
            fruitcount_sim::Disturbance::of_levels(wind_force_n, odometry_position_m, seed);
        Ok(o)
    }
}
