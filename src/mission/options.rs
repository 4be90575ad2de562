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
    /// The planner. Its `view_speed` is used as it is with [`PassSpeed::Plan`]; see
    /// [`MissionOptions::plan_params`].
    pub plan: PlanParams,
    /// How fast the views are passed.
    pub pass: PassSpeed,
    /// The fusion of the two sides.
    pub fusion: FusionParams,
    /// The camera's effects on its frames ([`CameraProfile::default`]: the ideal camera) and
    /// its sensor geometry.
    pub camera: CameraProfile,
    /// The faults injected ([`Faults::default`]: none), drawn from `seed`.
    pub faults: Faults,
    /// Keep every rendered frame in [`Mission::frames`](super::Mission::frames) (for recordings).
    pub keep_images: bool,
    /// Fly-through capture: the camera's frames at this rate, Hz, along the whole flight
    /// besides the views' ([`Mission::stream`](super::Mission::stream)); those that hold a
    /// mission bed face are counted, and every bed is fused in 3-D from all its usable frames.
    /// 0 (the default): the views' frames alone, each bed's two sides paired.
    pub stream_hz: f64,
}

/// Checks a fly-through capture's rate ([`MissionOptions::stream_hz`]): finite, ≥ 0 and at
/// most the flight's 50 Hz control rate (the trace it is read from).
///
/// # Errors
/// The words of what is wrong (`must be …, not …`).
pub fn check_stream_hz(hz: f64) -> Result<(), String> {
    let top = f64::from(FlightParams::default().control_hz);
    if hz.is_finite() && (0.0..=top).contains(&hz) {
        Ok(())
    } else {
        Err(format!(
            "must be a rate in Hz from 0 (off) to the {top} Hz control rate, not {hz}"
        ))
    }
}

/// How fast the UAV passes a viewpoint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PassSpeed {
    /// `plan.view_speed`, as it is.
    #[default]
    Plan,
    /// As fast as the camera's exposure allows
    /// ([`pass_speed_limit`](crate::cameras::pass_speed_limit)) at the views' standoff, within
    /// the tracker's speed limit: the default strategy's choice.
    Camera,
}

/// The cap on the speed at the views, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewSpeed {
    /// The cap, m/s (0: stopping at each).
    pub m_s: f64,
    /// Why (`the tracker's limit`, `a 10 ms exposure smears ≤ 4.5 px`, `as set`, `stopping at
    /// each`).
    pub from: String,
}

impl MissionOptions {
    /// The view speed of [`MissionOptions::pass`] for views `view` (the views fitted to the
    /// camera), and why.
    pub fn view_speed(&self, view: &ViewParams) -> ViewSpeed {
        let (m_s, from) = match self.pass {
            PassSpeed::Plan => (self.plan.view_speed, "as set".to_string()),
            PassSpeed::Camera => {
                let top = fruitcount_planner::Limits::icuas24().velocity[..2]
                    .iter()
                    .copied()
                    .fold(f64::INFINITY, f64::min);
                match crate::cameras::pass_speed_limit(&self.camera, view.standoff_m) {
                    Some(v) if v < top => (
                        v,
                        format!(
                            "a {:.0} ms exposure smears ≤ {:.1} px",
                            self.camera.exposure_time_s * 1e3,
                            crate::cameras::PASS_SMEAR_SHARE * crate::cameras::EXACT_SMEAR_PX
                        ),
                    ),
                    _ => (top, "the tracker's limit".to_string()),
                }
            }
        };
        if m_s <= 0.0 || self.plan.dwell_s > 0.0 {
            return ViewSpeed {
                m_s,
                from: "stopping at each".into(),
            };
        }
        ViewSpeed { m_s, from }
    }

    /// The planner's parameters for views `view`: `plan`, with the view speed of
    /// [`MissionOptions::view_speed`].
    pub fn plan_params(&self, view: &ViewParams) -> PlanParams {
        PlanParams {
            view_speed: self.view_speed(view).m_s,
            ..self.plan
        }
    }

    /// The defaults in the seeded world like the organisers' (made for the mission flown).
    pub fn seeded(seed: u64) -> Self {
        Self {
            world: WorldSource::organisers(seed),
            seed,
            flight: FlightParams::default(),
            detector: Detector::default(),
            view: ViewParams::default(),
            plan: PlanParams::default(),
            pass: PassSpeed::Plan,
            fusion: FusionParams::default(),
            camera: CameraProfile::default(),
            faults: Faults::default(),
            keep_images: false,
            stream_hz: 0.0,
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

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::eval::Strategy;

    fn view(standoff_m: f64) -> ViewParams {
        ViewParams {
            standoff_m,
            ..ViewParams::default()
        }
    }

    #[test]
    fn the_default_strategy_passes_the_views_as_fast_as_the_exposure_allows() {
        let mut o = MissionOptions::seeded(0);
        Strategy::Default.apply(&mut o);
        // An instant exposure: the tracker's limit.
        assert_eq!(o.plan_params(&view(3.0)).view_speed, 5.0);
        // 10 ms: 4.5 px of the reference camera's at 3 m is 3.54 m/s; farther is faster.
        o.camera = crate::cameras::profile("realsense_d435").unwrap();
        let d435 = o.plan_params(&view(3.0)).view_speed;
        assert!((d435 - 4.5 * 3.0 / (381.362 * 0.01)).abs() < 1e-9, "{d435}");
        assert!((o.plan_params(&view(3.4)).view_speed - d435 * 3.4 / 3.0).abs() < 1e-9);
        // A long exposure smears 9 px at 3 m and 1.42 m/s, the robustness matrix's row; the
        // pass takes half of it.
        o.camera.exposure_time_s = 0.05;
        assert!((o.plan_params(&view(3.0)).view_speed - 0.708).abs() < 1e-3);
        // A fast exposure is capped at the tracker's limit.
        o.camera.exposure_time_s = 0.001;
        assert_eq!(o.plan_params(&view(3.0)).view_speed, 5.0);
        assert_eq!(o.plan.steady_m, crate::eval::STEADY_M);
        assert_eq!(o.plan.distance_weight, crate::eval::DISTANCE_WEIGHT_S_PER_M);
        // The paper's strategy prices its tour by time alone, as before.
        Strategy::Paper.apply(&mut o);
        assert_eq!(o.plan.distance_weight, 0.0);
    }

    #[test]
    fn the_plans_view_speed_is_kept_as_set_and_by_the_paper() {
        let mut o = MissionOptions::seeded(0);
        o.camera = crate::cameras::profile("realsense_d435").unwrap();
        Strategy::Paper.apply(&mut o);
        assert_eq!(o.plan_params(&view(3.0)).view_speed, 0.0);
        let mut s = crate::settings::Settings::default();
        s.set("pass_speed", "0.6").unwrap();
        s.apply(&mut o).unwrap();
        assert_eq!(o.pass, PassSpeed::Plan);
        assert_eq!(o.plan_params(&view(3.0)).view_speed, 0.6);
    }
}
