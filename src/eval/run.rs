//! Flying the scheduled missions: one at a time ([`fly_scheduled`]), or all of a run in
//! parallel ([`run`]), with the chosen ones recorded as ROS 2 bags.

use super::results::{EvalSpec, Outcome, OutcomeLine, settings_of_line};
use super::schedule::schedule;
use crate::mission::MissionOptions;
use crate::mission::run_mission;
use crate::settings::Settings;
use crate::{Error, Result};
use rayon::prelude::*;

/// Flies mission `index` of evaluation seed `seed` with `settings`: a pure function of its
/// inputs, the task an executor (a thread, a process, a Dask worker) runs. Its record line
/// (JSON, no newline: byte for byte the line `fruitcount eval` writes for it) and record.
///
/// # Errors
/// Invalid detector settings; mission failures (bugs for scheduled missions).
pub fn fly_scheduled(seed: u64, index: u64, settings: &Settings) -> Result<(String, Outcome)> {
    fly_and_record(seed, index, settings, None)
}

/// Which missions of an evaluation are recorded as ROS 2 bags, and where.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagSelection {
    /// The folder (it must exist); mission i goes to `mission_<i>.mcap` (4 digits at least).
    pub dir: std::path::PathBuf,
    /// The indices to record, sorted (None: all).
    pub only: Option<Vec<u64>>,
}

impl BagSelection {
    /// The file of mission `index`, if it is to be recorded.
    pub fn path_of(&self, index: u64) -> Option<std::path::PathBuf> {
        let chosen = self
            .only
            .as_ref()
            .is_none_or(|v| v.binary_search(&index).is_ok());
        chosen.then(|| self.dir.join(format!("mission_{index:04}.mcap")))
    }
}

/// Parses a list of mission indices: `3`, `0,5,9`, `10-19`, or a mix (`0,10-19`).
///
/// # Errors
/// [`Error::Usage`] naming the bad item.
pub fn parse_indices(text: &str) -> Result<Vec<u64>> {
    let mut out = Vec::new();
    for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let bad = || Error::Usage(format!("`{item}` is not a mission index or a range a-b"));
        match item.split_once('-') {
            Some((a, b)) => {
                let (a, b): (u64, u64) = (
                    a.trim().parse().map_err(|_| bad())?,
                    b.trim().parse().map_err(|_| bad())?,
                );
                if b < a || b - a > 1_000_000 {
                    return Err(bad());
                }
                out.extend(a..=b);
            }
            None => out.push(item.parse().map_err(|_| bad())?),
        }
    }
    if out.is_empty() {
        return Err(Error::Usage(format!("no mission indices in `{text}`")));
    }
    out.sort_unstable();
    out.dedup();
    Ok(out)
}

/// Flies mission `index` and, when `recording` chooses it, writes its ROS 2 bag.
///
/// # Errors
/// Mission failures; the recording's write failures.
pub fn fly_and_record(
    seed: u64,
    index: u64,
    settings: &Settings,
    recording: Option<&BagSelection>,
) -> Result<(String, Outcome)> {
    let s = schedule(seed, index);
    let mut options = MissionOptions::seeded(s.world_seed);
    settings.apply(&mut options)?;
    let bag = recording.and_then(|r| r.path_of(index));
    options.keep_images = bag.is_some();
    let m = run_mission(&s.spec, &options)?;
    if let Some(path) = &bag {
        crate::recording::write(&m, path)?;
    }
    let line = serde_json::to_string(&OutcomeLine {
        index,
        eval_seed: seed,
        strategy: settings.strategy,
        settings: settings_of_line(settings),
        report: &m.report,
    })
    .map_err(Error::internal)?;
    let record: Outcome = serde_json::from_str(&line).map_err(Error::internal)?;
    Ok((line, record))
}

/// Runs missions `0..spec.missions` not in `done`, in parallel on the current rayon pool, and
/// hands each finished one to `sink` (in completion order, from one thread at a time).
///
/// # Errors
/// The first mission failure, or the first error `sink` returns (the missions already handed
/// over stay handed over).
pub fn run(
    spec: &EvalSpec,
    done: &[u64],
    sink: &mut (dyn FnMut(&str, &Outcome) -> Result<()> + Send),
) -> Result<()> {
    run_recorded(spec, done, None, sink)
}

/// [`run`], writing the ROS 2 bags of the missions `recording` chooses.
///
/// # Errors
/// As [`run`], and the recordings' write failures.
pub fn run_recorded(
    spec: &EvalSpec,
    done: &[u64],
    recording: Option<&BagSelection>,
    sink: &mut (dyn FnMut(&str, &Outcome) -> Result<()> + Send),
) -> Result<()> {
    let todo: Vec<u64> = (0..spec.missions)
        .filter(|i| done.binary_search(i).is_err())
        .collect();
    let sink = std::sync::Mutex::new(sink);
    todo.par_iter().try_for_each(|&i| -> Result<()> {
        let (line, record) = fly_and_record(spec.seed, i, &spec.settings, recording)?;
        let mut sink = sink
            .lock()
            .map_err(|_| Error::internal("a mission thread panicked"))?;
        (*sink)(&line, &record)
    })
}
