//! Evaluation at scale (`fruitcount eval`): the paper's mission scheduler, strategies,
//! parallel runs appending one JSON line per mission, resuming, and the paper's tables.
//!
//! - **Scheduler** ([`schedule`]): mission `i` of seed `S` draws, from a ChaCha8 stream
//!   seeded by `S` and numbered `i`, a species (uniform over the three), a number of beds
//!   (uniform 1..=27), that many distinct beds (a partial Fisher–Yates shuffle, then sorted)
//!   and the seed of a random plant configuration. It is a pure function of `(S, i)`.
//! - **Strategies** ([`Strategy`]): `default`, the project's (viewpoints passed at speed, no
//!   stop), and `paper`, Szolc et al.'s in this simulator (the same viewpoints, 3 m from the
//!   plant plane and 0.7 m above the plant centre, stopping and hovering at each, a TSP tour,
//!   aisle changes around the shelf ends).
//! - **Records**: one JSON object per line: the mission report of `fruitcount mission --json`
//!   plus `index`, `seed` and `strategy`. Lines are appended and flushed as missions finish,
//!   in completion order, so a killed run keeps every finished mission and a rerun with the
//!   same file skips them.
//! - **Summary** ([`Summary`]): Table 1 (the mean of each score term) and Table 2 (missions
//!   with missing beds, collisions, counting errors, voided).

use crate::mission::{MissionOptions, MissionReport, run_mission};
use crate::plan::MissionSpec;
use crate::score::Points;
use crate::{Error, Result};
use fruitcount_sim::{BedId, Species};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::Path;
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
#[serde(rename_all = "lowercase")]
pub enum Strategy {
    /// The project's: the planner's defaults (viewpoints passed at up to the view speed).
    Default,
    /// The paper's: the same viewpoints, stopping and hovering at each.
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
        let mut o = MissionOptions::random(world_seed);
        self.apply(&mut o);
        o
    }

    /// Sets the strategy's planning choices in `options`.
    pub fn apply(self, options: &mut MissionOptions) {
        match self {
            Strategy::Default => {
                let d = fruitcount_planner::PlanParams::default();
                options.plan.view_speed = d.view_speed;
                options.plan.dwell_s = d.dwell_s;
            }
            Strategy::Paper => {
                options.plan.view_speed = 0.0;
                options.plan.dwell_s = PAPER_DWELL_S;
            }
        }
    }
}

/// How long the paper's strategy hovers at each viewpoint before going on, s (the time to
/// settle and take the picture).
pub const PAPER_DWELL_S: f64 = 1.0;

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

/// One line of a results file, as written: the mission report (whose `seed` is the mission's
/// own: `fruitcount mission <its plant and beds> --seed <seed>` flies it again) plus the
/// mission's index, the evaluation's seed and the strategy.
#[derive(Debug, Serialize)]
pub struct RecordOut<'a> {
    /// The mission's index.
    pub index: u64,
    /// The evaluation seed.
    pub eval_seed: u64,
    /// The strategy.
    pub strategy: Strategy,
    /// The mission report.
    #[serde(flatten)]
    pub report: &'a MissionReport,
}

/// Counted and true fruit of one bed, as read back.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BedRecord {
    /// The bed.
    pub bed: u8,
    /// Counted.
    pub count: usize,
    /// True.
    pub truth: usize,
    /// Sides seen (frames taken of it).
    pub sides_seen: usize,
}

/// One line of a results file, as read back (the fields the tables need).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// The mission's index.
    pub index: u64,
    /// The evaluation seed.
    pub eval_seed: u64,
    /// The mission's own seed (plant configuration and image noise).
    pub seed: u64,
    /// The strategy.
    pub strategy: Strategy,
    /// The species.
    pub plant: String,
    /// The beds.
    pub beds: Vec<u8>,
    /// Counted.
    pub count: usize,
    /// True.
    pub truth: usize,
    /// Per bed.
    pub per_bed: Vec<BedRecord>,
    /// Mission time, s.
    pub time_s: f64,
    /// Distance flown, m.
    pub distance_m: f64,
    /// Collision events.
    pub collisions: usize,
    /// Why void, or None.
    pub void: Option<String>,
    /// The score.
    pub points: Points,
}

impl Record {
    /// Whether some bed was not seen from both sides.
    pub fn missing_beds(&self) -> bool {
        self.per_bed.iter().any(|b| b.sides_seen < 2)
    }
}

/// A count and its share of the missions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Share {
    /// How many missions.
    pub missions: usize,
    /// Their share, 0..1.
    pub share: f64,
}

/// The paper's Tables 1 and 2 over a set of missions.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Missions summarised.
    pub missions: usize,
    /// Table 1: the mean of each term (p_f, p_t, p_d, p_c) and of the total.
    pub mean: Points,
    /// Table 2: missions where some bed was not seen from both sides.
    pub missing_beds: Share,
    /// Missions with at least one collision.
    pub with_collisions: Share,
    /// Missions whose count is not the truth.
    pub counting_errors: Share,
    /// Void missions.
    pub voided: Share,
    /// Mean mission time, s.
    pub mean_time_s: f64,
    /// Mean distance flown, m.
    pub mean_distance_m: f64,
    /// Mean number of beds.
    pub mean_beds: f64,
}

impl Summary {
    /// The summary of `records` (in any order).
    ///
    /// # Errors
    /// [`Error::Usage`] for no records.
    pub fn of(records: &[Record]) -> Result<Self> {
        let n = records.len();
        if n == 0 {
            return Err(Error::Usage("no missions to summarise".into()));
        }
        let mean = |f: &dyn Fn(&Record) -> f64| records.iter().map(f).sum::<f64>() / n as f64;
        let share = |f: &dyn Fn(&Record) -> bool| {
            let k = records.iter().filter(|r| f(r)).count();
            Share {
                missions: k,
                share: k as f64 / n as f64,
            }
        };
        Ok(Self {
            missions: n,
            mean: Points {
                fruit: mean(&|r| r.points.fruit),
                time: mean(&|r| r.points.time),
                distance: mean(&|r| r.points.distance),
                collision: mean(&|r| r.points.collision),
                total: mean(&|r| r.points.total),
            },
            missing_beds: share(&|r| r.missing_beds()),
            with_collisions: share(&|r| r.collisions > 0),
            counting_errors: share(&|r| r.count != r.truth),
            voided: share(&|r| r.void.is_some()),
            mean_time_s: mean(&|r| r.time_s),
            mean_distance_m: mean(&|r| r.distance_m),
            mean_beds: mean(&|r| r.beds.len() as f64),
        })
    }

    /// The two tables as text.
    pub fn text(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let m = &self.mean;
        let _ = writeln!(s, "Table 1: mean score over {} missions", self.missions);
        let _ = writeln!(s, "  p_f (fruit)      {:8.2}", m.fruit);
        let _ = writeln!(s, "  p_t (time)       {:8.2}", m.time);
        let _ = writeln!(s, "  p_d (distance)   {:8.2}", m.distance);
        let _ = writeln!(s, "  p_c (collisions) {:8.2}", m.collision);
        let _ = writeln!(s, "  p   (total)      {:8.2}", m.total);
        let _ = writeln!(s, "Table 2: missions with problems");
        for (name, x) in [
            ("missing beds", self.missing_beds),
            ("collisions", self.with_collisions),
            ("counting errors", self.counting_errors),
            ("voided", self.voided),
        ] {
            let _ = writeln!(
                s,
                "  {name:<16} {:5}  {:6.2} %",
                x.missions,
                100.0 * x.share
            );
        }
        let _ = writeln!(
            s,
            "mean mission: {:.1} beds, {:.1} s, {:.1} m",
            self.mean_beds, self.mean_time_s, self.mean_distance_m
        );
        s
    }
}

/// Reads a results file. Every line must be a record; an empty or missing file has none.
///
/// # Errors
/// [`Error::Format`] naming the first line that is not a record; [`Error::Io`].
pub fn read_records(path: &Path) -> Result<Vec<Record>> {
    Ok(read_file(path)?.into_iter().map(|(r, _)| r).collect())
}

/// A results file's records as the lines written, with their mission indices.
///
/// # Errors
/// As [`read_records`].
pub fn read_lines(path: &Path) -> Result<Vec<(u64, String)>> {
    Ok(read_file(path)?
        .into_iter()
        .map(|(r, line)| (r.index, line))
        .collect())
}

/// Every line of a results file, parsed.
fn read_file(path: &Path) -> Result<Vec<(Record, String)>> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(Error::read(path, e)),
    };
    let mut out = Vec::new();
    let lines: Vec<&str> = text.split('\n').collect();
    for (k, line) in lines.iter().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let record: Record = serde_json::from_str(line).map_err(|e| Error::Format {
            path: path.to_path_buf(),
            message: if k + 1 == lines.len() {
                format!(
                    "the last line is incomplete or not a mission record ({e}); an interrupted \
                     write leaves such a line: remove it, then resume"
                )
            } else {
                format!(
                    "line {} is not a mission record of `fruitcount eval`: {e}",
                    k + 1
                )
            },
        })?;
        out.push((record, (*line).to_string()));
    }
    Ok(out)
}

/// What an evaluation run is asked to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EvalSpec {
    /// Missions 0..missions.
    pub missions: u64,
    /// The evaluation seed.
    pub seed: u64,
    /// The strategy.
    pub strategy: Strategy,
}

/// Checks a results file's records against the run: the same seed and strategy, no index
/// twice. Returns the indices already done.
///
/// # Errors
/// [`Error::Format`] naming the mismatch.
pub fn check_records(path: &Path, records: &[Record], spec: &EvalSpec) -> Result<Vec<u64>> {
    let bad = |message: String| Error::Format {
        path: path.to_path_buf(),
        message,
    };
    let mut done: Vec<u64> = Vec::with_capacity(records.len());
    for r in records {
        if r.eval_seed != spec.seed {
            return Err(bad(format!(
                "holds missions of seed {}, not {}: give another --out, or --seed {}",
                r.eval_seed, spec.seed, r.eval_seed
            )));
        }
        if r.strategy != spec.strategy {
            return Err(bad(format!(
                "holds missions of strategy {}, not {}: give another --out",
                r.strategy.name(),
                spec.strategy.name()
            )));
        }
        let expected = schedule(spec.seed, r.index);
        let beds: Vec<u8> = expected.spec.beds.iter().map(|b| b.get()).collect();
        if r.beds != beds
            || r.plant != expected.spec.plant.mission_name()
            || r.seed != expected.world_seed
        {
            return Err(bad(format!(
                "mission {} is not the one seed {} schedules ({} {:?}): the file was made by \
                 another version or edited",
                r.index,
                spec.seed,
                expected.spec.plant.mission_name(),
                beds
            )));
        }
        done.push(r.index);
    }
    done.sort_unstable();
    if let Some(w) = done.windows(2).find(|w| w[0] == w[1]) {
        return Err(bad(format!("mission {} appears twice", w[0])));
    }
    Ok(done)
}

/// Flies one scheduled mission with a strategy; its record line (JSON, no newline) and record.
///
/// # Errors
/// Mission failures (bugs for scheduled missions).
pub fn fly_scheduled(seed: u64, index: u64, strategy: Strategy) -> Result<(String, Record)> {
    fly_and_record(seed, index, strategy, None)
}

/// Which missions of an evaluation are recorded as ROS 2 bags, and where.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Recording {
    /// The folder (it must exist); mission i goes to `mission_<i>.mcap` (4 digits at least).
    pub dir: std::path::PathBuf,
    /// The indices to record, sorted (None: all).
    pub only: Option<Vec<u64>>,
}

impl Recording {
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
    strategy: Strategy,
    recording: Option<&Recording>,
) -> Result<(String, Record)> {
    let s = schedule(seed, index);
    let mut options = strategy.options(s.world_seed);
    let bag = recording.and_then(|r| r.path_of(index));
    options.keep_images = bag.is_some();
    let m = run_mission(&s.spec, &options)?;
    if let Some(path) = &bag {
        crate::record::record(&m, path)?;
    }
    let line = serde_json::to_string(&RecordOut {
        index,
        eval_seed: seed,
        strategy,
        report: &m.report,
    })
    .map_err(Error::internal)?;
    let record: Record = serde_json::from_str(&line).map_err(Error::internal)?;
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
    sink: &mut (dyn FnMut(&str, &Record) -> Result<()> + Send),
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
    recording: Option<&Recording>,
    sink: &mut (dyn FnMut(&str, &Record) -> Result<()> + Send),
) -> Result<()> {
    let todo: Vec<u64> = (0..spec.missions)
        .filter(|i| done.binary_search(i).is_err())
        .collect();
    let sink = std::sync::Mutex::new(sink);
    todo.par_iter().try_for_each(|&i| -> Result<()> {
        let (line, record) = fly_and_record(spec.seed, i, spec.strategy, recording)?;
        let mut sink = sink
            .lock()
            .map_err(|_| Error::internal("a mission thread panicked"))?;
        (*sink)(&line, &record)
    })
}

/// Appends a record line to an open results file and flushes it.
///
/// # Errors
/// [`Error::Io`].
pub fn append_line(file: &mut std::fs::File, path: &Path, line: &str) -> Result<()> {
    let mut buf = Vec::with_capacity(line.len() + 1);
    buf.extend_from_slice(line.as_bytes());
    buf.push(b'\n');
    file.write_all(&buf)
        .and_then(|()| file.flush())
        .map_err(|e| Error::write(path, e))
}

/// How one results file fares against another on the missions they share (the same
/// evaluation seed and index: the same mission and world).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Comparison {
    /// Missions in both files.
    pub common: usize,
    /// Missions where the first scores more.
    pub wins: usize,
    /// Missions where both score the same.
    pub ties: usize,
    /// Missions where the second scores more.
    pub losses: usize,
    /// The mean of the first's totals over the second's, on the common missions.
    pub ratio_of_means: f64,
    /// The median of the per-mission ratios of totals (missions where the second scored > 0).
    pub median_ratio: Option<f64>,
}

impl Comparison {
    /// `a` against `b`.
    pub fn of(a: &[Record], b: &[Record]) -> Self {
        let key = |r: &Record| (r.eval_seed, r.index);
        let totals_b: std::collections::HashMap<(u64, u64), f64> =
            b.iter().map(|s| (key(s), s.points.total)).collect();
        let pairs: Vec<(f64, f64)> = a
            .iter()
            .filter_map(|r| totals_b.get(&key(r)).map(|&t| (r.points.total, t)))
            .collect();
        let wins = pairs.iter().filter(|p| p.0 > p.1).count();
        let ties = pairs.iter().filter(|p| p.0 == p.1).count();
        let (sa, sb) = pairs
            .iter()
            .fold((0.0, 0.0), |(x, y), p| (x + p.0, y + p.1));
        let mut ratios: Vec<f64> = pairs
            .iter()
            .filter(|p| p.1 > 0.0)
            .map(|p| p.0 / p.1)
            .collect();
        ratios.sort_by(f64::total_cmp);
        let median_ratio = (!ratios.is_empty()).then(|| {
            let m = ratios.len() / 2;
            if ratios.len() % 2 == 1 {
                ratios[m]
            } else {
                (ratios[m - 1] + ratios[m]) / 2.0
            }
        });
        Self {
            common: pairs.len(),
            wins,
            ties,
            losses: pairs.len() - wins - ties,
            ratio_of_means: if sb != 0.0 { sa / sb } else { f64::NAN },
            median_ratio,
        }
    }
}

/// Tables 1 and 2 side by side, one column per results file, then each file against the first.
pub fn comparison_text(
    names: &[String],
    summaries: &[Summary],
    against_first: &[Comparison],
) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let w = names.iter().map(|n| n.len()).max().unwrap_or(0).max(10);
    let row = |s: &mut String, label: &str, cells: Vec<String>| {
        let _ = write!(s, "  {label:<18}");
        for c in cells {
            let _ = write!(s, " {c:>w$}");
        }
        s.push('\n');
    };
    let _ = writeln!(s, "Table 1: mean score");
    row(&mut s, "", names.to_vec());
    row(
        &mut s,
        "missions",
        summaries.iter().map(|x| x.missions.to_string()).collect(),
    );
    type Mean = fn(&Summary) -> f64;
    let means: [(&str, Mean); 5] = [
        ("p_f (fruit)", |x| x.mean.fruit),
        ("p_t (time)", |x| x.mean.time),
        ("p_d (distance)", |x| x.mean.distance),
        ("p_c (collisions)", |x| x.mean.collision),
        ("p   (total)", |x| x.mean.total),
    ];
    for (label, f) in means {
        row(
            &mut s,
            label,
            summaries.iter().map(|x| format!("{:.2}", f(x))).collect(),
        );
    }
    let _ = writeln!(s, "Table 2: missions with problems");
    type Count = fn(&Summary) -> Share;
    let counts: [(&str, Count); 4] = [
        ("missing beds", |x| x.missing_beds),
        ("collisions", |x| x.with_collisions),
        ("counting errors", |x| x.counting_errors),
        ("voided", |x| x.voided),
    ];
    for (label, f) in counts {
        row(
            &mut s,
            label,
            summaries
                .iter()
                .map(|x| format!("{} ({:.1} %)", f(x).missions, 100.0 * f(x).share))
                .collect(),
        );
    }
    row(
        &mut s,
        "mean time, s",
        summaries
            .iter()
            .map(|x| format!("{:.1}", x.mean_time_s))
            .collect(),
    );
    row(
        &mut s,
        "mean distance, m",
        summaries
            .iter()
            .map(|x| format!("{:.1}", x.mean_distance_m))
            .collect(),
    );
    for (name, c) in names.iter().skip(1).zip(against_first) {
        let median = c
            .median_ratio
            .map_or("n/a".to_string(), |m| format!("{m:.3}"));
        let _ = writeln!(
            s,
            "{} against {name}: {} common missions, better on {}, equal on {}, worse on {}; ratio of means {:.3}, median ratio {median}",
            names[0], c.common, c.wins, c.ties, c.losses, c.ratio_of_means
        );
    }
    s
}
