//! The paper's mission scheduler and the strategies a mission is flown with.

use crate::mission::{MissionOptions, PassSpeed};
use crate::plan::MissionSpec;
use crate::{Error, Result};
use fruitcount_sim::{BedId, Species};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::str::FromStr;

/// A mission drawn by the scheduler.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Scheduled {
    /// Its index in the evaluation.
    pub index: u64,
    /// The mission.
    pub spec: MissionSpec,
    /// The seed of its random plant configuration (and of its image noise).
    pub world_seed: u64,
}

/// Mission `index` of evaluation seed `seed` (see the module header).
pub fn schedule(seed: u64, index: u64) -> Scheduled {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index);
    let plant = Species::ALL[rng.random_range(0..3)];
    let n = rng.random_range(1..=27usize);
    let mut beds: Vec<u8> = (1..=27).collect();
    for k in 0..n {
        let j = rng.random_range(k..27);
        beds.swap(k, j);
    }
    beds.truncate(n);
    beds.sort_unstable();
    let world_seed = rng.random::<u64>();
    Scheduled {
        index,
        spec: MissionSpec {
            plant,
            beds: beds
                .into_iter()
                .map(|b| {
                    let k = usize::from(b - 1);
                    BedId::from_indices(k / 9, (k % 9) / 3, k % 3)
                })
                .collect(),
        },
        world_seed,
    }
}

/// How missions are flown.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase", try_from = "String")]
pub enum Strategy {
    /// The project's: each face's view chosen among those that cover it so that the tour costs
    /// least ([`PlanParams::choose_views`](fruitcount_planner::PlanParams::choose_views)), and
    /// passed as fast as the camera's exposure allows ([`PassSpeed::Camera`]), nearly level
    /// ([`STEADY_M`]).
    Default,
    /// The paper's: the standard viewpoints, stopping and hovering at each.
    Paper,
}

impl Strategy {
    /// Every strategy.
    pub const ALL: [Strategy; 2] = [Strategy::Default, Strategy::Paper];

    /// Its name.
    pub fn name(self) -> &'static str {
        match self {
            Strategy::Default => "default",
            Strategy::Paper => "paper",
        }
    }

    /// The mission options of this strategy for a random configuration of `world_seed`.
    pub fn options(self, world_seed: u64) -> MissionOptions {
        let mut o = MissionOptions::seeded(world_seed);
        self.apply(&mut o);
        o
    }

    /// Sets the strategy's planning choices in `options`.
    pub fn apply(self, options: &mut MissionOptions) {
        match self {
            Strategy::Default => {
                let d = fruitcount_planner::PlanParams::default();
                options.pass = PassSpeed::Camera;
                options.plan.dwell_s = d.dwell_s;
                options.plan.steady_m = STEADY_M;
                options.plan.steady_s = STEADY_S;
                options.plan.choose_views = true;
                options.plan.distance_weight = DISTANCE_WEIGHT_S_PER_M;
            }
            Strategy::Paper => {
                options.pass = PassSpeed::Plan;
                options.plan.view_speed = 0.0;
                options.plan.dwell_s = PAPER_DWELL_S;
                options.plan.steady_m = 0.0;
                options.plan.steady_s = 0.0;
                options.plan.choose_views = false;
                options.plan.distance_weight = 0.0;
            }
        }
    }
}

/// Half-length of the default strategy's steady pass around each view, m: the horizontal
/// acceleration is at most 0.5 m/s² for 0.15 m either side, so the camera is nearly level at
/// the capture (a tilt of about 3°, against 9° when braking at full acceleration up to it).
pub const STEADY_M: f64 = 0.15;

/// The least time of the default strategy's steady pass on either side of a view at its
/// speed, s ([`PlanParams::steady_s`](fruitcount_planner::PlanParams::steady_s)): a view
/// passed at 4 m/s right after the planner switched from full acceleration to full braking
/// was taken with the body still swinging, rolled 20° (the 0.15 m stretch lasts 37 ms there);
/// 0.3 s lets the attitude settle, for 0.2 s more of a 144 s flight.
pub const STEADY_S: f64 = 0.3;

/// What a metre of path is worth in seconds in the default strategy's tour
/// ([`PlanParams::distance_weight`](fruitcount_planner::PlanParams::distance_weight)): the
/// score's exchange rate. A metre lowers p_d by 2 p_d / 150 and a second lowers p_t by
/// p_t / 100, so a metre is worth (4/3) p_d / p_t seconds: 1.5 s with the mean terms of the
/// 500 missions of seed 1 (p_d 25.3, p_t 22.0), from 1.5 for 27 beds to 2.5 for one. Between
/// 1.5 and 6 the mean score of 120 missions is the same to 0.01; without it (time alone) it is
/// 1.5 points lower.
pub const DISTANCE_WEIGHT_S_PER_M: f64 = 1.5;

/// How long the paper's strategy hovers at each viewpoint before going on, s (the time to
/// settle and take the picture).
pub const PAPER_DWELL_S: f64 = 1.0;

impl TryFrom<String> for Strategy {
    type Error = Error;
    fn try_from(s: String) -> Result<Self> {
        s.parse()
    }
}

impl FromStr for Strategy {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        Strategy::ALL
            .into_iter()
            .find(|k| k.name() == s.to_ascii_lowercase())
            .ok_or_else(|| {
                Error::Usage(format!("unknown strategy `{s}`: expected default or paper"))
            })
    }
}
