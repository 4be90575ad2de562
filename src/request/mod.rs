//! Requests: what a front end (the command line, Python) asks for, validated here once, by one
//! rule per choice, and run here.
//!
//! # How it works
//!
//! 1. A front end parses its own syntax (clap flags, Python keywords) into a request struct of
//!    plain values ([`MissionRequest`], [`ReplayRequest`], [`RenderRequest`], [`PlanRequest`],
//!    [`EvalRequest`], [`CalibrateRequest`], [`NodeRequest`], [`SimRequest`]) — the parsed arguments, kept apart from the validated ones as ripgrep
//!    keeps `LowArgs` apart from `HiArgs`.
//! 2. `validate()` applies every rule and turns the request into a job (`MissionJob`, …) whose
//!    fields are the library's own types: a [`MissionSpec`](crate::plan::MissionSpec), a built
//!    [`Detector`](crate::vision::Detector), a checked output folder. A rule's error is one
//!    [`crate::Error::Usage`] line that names the choice in plain words, the same
//!    from both front ends.
//! 3. `run()` does the work, figures and recordings included, and returns what the front end
//!    prints.
//!
//! Nothing is flown, rendered or written before every rule of a request has passed.

mod calibrate;
mod eval;
mod mission;
mod node;
mod render;
mod replay;
mod sim;
mod stack;

pub use crate::eval::ResultsFile;
pub use calibrate::{CalibrateJob, CalibrateReport, CalibrateRequest, LearnedRange, PhotoCounts};
pub use eval::{EvalDone, EvalJob, EvalRequest, Progress, Summarized, summarize};
pub use mission::{MissionDone, MissionJob, MissionRequest};
pub use node::{NodeJob, NodeRequest};
pub use render::{PlanDone, PlanRequest, RenderDone, RenderRequest, coco_json};
pub use replay::{ReplayJob, ReplayRequest};
pub use sim::{SimJob, SimRequest};
pub use stack::{StackJob, StackRequest};

use crate::error::{Error, Result};
use crate::view::WorldSource;

impl WorldSource {
    /// The world a user chose: a scenario (built-in name or file), or the seeded configuration
    /// of `seed` placed by `world` (a generator name or file; `organisers` when not given), or
    /// its procedural plants; the `default` scenario when nothing is chosen.
    ///
    /// ```
    /// use fruitcount::view::{Generator, WorldSource};
    /// assert_eq!(WorldSource::from_choices(None, None, false, None)?, WorldSource::Scenario("default".into()));
    /// assert_eq!(WorldSource::from_choices(None, Some(3), false, None)?, WorldSource::organisers(3));
    /// assert_eq!(
    ///     WorldSource::from_choices(None, Some(3), false, Some("uniform"))?,
    ///     WorldSource::Seeded { seed: 3, generator: Generator::Uniform },
    /// );
    /// assert_eq!(WorldSource::from_choices(None, Some(3), true, None)?, WorldSource::Procedural(3));
    /// assert!(WorldSource::from_choices(Some("eval_1"), Some(3), false, None).is_err());
    /// assert!(WorldSource::from_choices(Some("eval_1"), None, false, Some("uniform")).is_err());
    /// # Ok::<(), fruitcount::Error>(())
    /// ```
    ///
    /// # Errors
    /// [`Error::Usage`]: a scenario with a seed, with procedural plants or with a generator,
    /// procedural plants without a seed or with a generator, an unknown generator.
    pub fn from_choices(
        scenario: Option<&str>,
        seed: Option<u64>,
        procedural: bool,
        world: Option<&str>,
    ) -> Result<Self> {
        if world.is_some() {
            if scenario.is_some() {
                return Err(Error::Usage(
                    "a scenario has its own plants: give --world with a seed, not with a scenario"
                        .into(),
                ));
            }
            if procedural {
                return Err(Error::Usage(
                    "procedural plants are placed as the uniform world's: give --world or \
                     --procedural, not both"
                        .into(),
                ));
            }
        }
        let generator = world.map(crate::view::Generator::named).transpose()?;
        match (scenario, seed, procedural) {
            (Some(_), _, true) => Err(Error::Usage(
                "procedural plants replace a scenario's: give a seed instead of a scenario".into(),
            )),
            (Some(_), Some(_), false) => Err(Error::Usage(
                "give a scenario or a seed of a generated world, not both".into(),
            )),
            (Some(s), None, false) => Ok(WorldSource::Scenario(s.to_string())),
            (None, Some(seed), true) => Ok(WorldSource::Procedural(seed)),
            (None, Some(seed), false) => Ok(WorldSource::Seeded {
                seed,
                generator: generator.unwrap_or_default(),
            }),
            (None, None, true) => Err(Error::Usage("procedural plants need a seed".into())),
            (None, None, false) => match generator {
                None => Ok(WorldSource::Scenario("default".into())),
                Some(generator) => Ok(WorldSource::Seeded { seed: 0, generator }),
            },
        }
    }
}

/// `value` as a non-negative finite amount of `what`.
/// A fault profile as asked for: a file (`--faults FILE.toml`), then `kind=rate` or
/// `kind.key=value` items over it (`--fault frame_drop=0.5`).
///
/// # Errors
/// [`Error::Sim`] naming the file or the item.
pub fn faults_of(
    file: Option<&std::path::Path>,
    items: &[String],
) -> Result<fruitcount_sim::Faults> {
    let mut faults = match file {
        Some(path) => fruitcount_sim::Faults::load(path)?,
        None => fruitcount_sim::Faults::default(),
    };
    for item in items {
        faults.set(item)?;
    }
    Ok(faults)
}

pub(crate) fn non_negative(what: &str, value: f64) -> Result<f64> {
    if value >= 0.0 && value.is_finite() {
        Ok(value)
    } else {
        Err(Error::Usage(format!(
            "{what} must be a finite value ≥ 0, not {value}"
        )))
    }
}

/// A species name the detector knows, if given (`fruit: …` errors, the same from every front end).
///
/// # Errors
/// [`Error::Usage`] for another name.
pub fn parse_fruit(name: Option<&str>) -> Result<Option<crate::vision::Fruit>> {
    name.map(str::parse::<crate::vision::Fruit>)
        .transpose()
        .map_err(|e| Error::Usage(format!("fruit: {e}")))
}

/// Checks that `dir` exists (or can be made) and can be written into, before hours of work.
pub(crate) fn check_writable_dir(dir: &std::path::Path) -> Result<()> {
    let io = |e| Error::Io {
        action: "write into",
        path: dir.to_path_buf(),
        source: e,
    };
    std::fs::create_dir_all(dir).map_err(io)?;
    let probe = dir.join(".fruitcount-write-test");
    std::fs::write(&probe, b"").map_err(io)?;
    std::fs::remove_file(&probe).map_err(io)
}
