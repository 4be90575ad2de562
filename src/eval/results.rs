//! The results file: one JSON line per mission, appended and flushed as missions finish, read
//! back and checked before a run resumes. A foreign or damaged file is refused, never
//! truncated; the one thing a resume removes is an unterminated last line, which only a
//! write cut short (a killed process, a full disk) leaves, and whose mission is flown again.

use super::schedule::{Strategy, schedule};
use crate::mission::MissionReport;
use crate::score::Points;
use crate::settings::Settings;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};

/// One line of a results file, as written: the mission report (whose `seed` is the mission's
/// own: `fruitcount mission <its plant and beds> --seed <seed>` flies it again) plus the
/// mission's index, the evaluation's seed, the strategy and, when any other setting is not the
/// default, the settings.
#[derive(Debug, Serialize)]
pub struct OutcomeLine<'a> {
    /// The mission's index.
    pub index: u64,
    /// The evaluation seed.
    pub eval_seed: u64,
    /// The strategy.
    pub strategy: Strategy,
    /// The other settings, when one is not the default ([`settings_of_line`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub settings: Option<serde_json::Value>,
    /// The mission report.
    #[serde(flatten)]
    pub report: &'a MissionReport,
}

/// Counted and true fruit of one bed, as read back.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BedOutcome {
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
pub struct Outcome {
    /// The mission's index.
    pub index: u64,
    /// The evaluation seed.
    pub eval_seed: u64,
    /// The mission's own seed (plant configuration and image noise).
    pub seed: u64,
    /// The strategy.
    pub strategy: Strategy,
    /// The other settings, when one was not the default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settings: Option<serde_json::Value>,
    /// The world (`organisers seed 7`; `random seed 7` in files written before the
    /// organisers-like worlds, whose worlds were the uniform ones).
    #[serde(default)]
    pub world: String,
    /// The species.
    pub plant: String,
    /// The beds.
    pub beds: Vec<u8>,
    /// Counted.
    pub count: usize,
    /// True.
    pub truth: usize,
    /// Per bed.
    pub per_bed: Vec<BedOutcome>,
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
    /// Whether every bed was counted from both sides (records before faults existed: true).
    #[serde(default = "yes")]
    pub complete: bool,
    /// The mission's bounds (absent in records written before them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bound: Option<crate::bound::MissionBound>,
    /// The faults, when some were injected or noticed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub faults: Option<FaultsOutcome>,
}

/// The faults of a mission as its record keeps them (the report's `faults`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaultsOutcome {
    /// The per-mission faults drawn.
    pub injected: Vec<serde_json::Value>,
    /// What the mission noticed and did.
    pub noticed: Vec<serde_json::Value>,
}

fn yes() -> bool {
    true
}

impl Outcome {
    /// Whether some bed was not seen from both sides.
    pub fn missing_beds(&self) -> bool {
        self.per_bed.iter().any(|b| b.sides_seen < 2)
    }
}

/// Reads a results file. Every line must be a record, but for an unterminated last line that
/// is not a whole record (a write cut short, or one being written), which is left out; an
/// empty or missing file has none.
///
/// # Errors
/// [`Error::Format`] naming the first line that is not a record; [`Error::Io`].
pub fn read_records(path: &Path) -> Result<Vec<Outcome>> {
    Ok(read_file(path)?
        .records
        .into_iter()
        .map(|(r, _)| r)
        .collect())
}

/// A results file's records as the lines written, with their mission indices (an
/// unterminated last line left out).
///
/// # Errors
/// As [`read_records`].
pub fn read_lines(path: &Path) -> Result<Vec<(u64, String)>> {
    Ok(read_file(path)?
        .records
        .into_iter()
        .map(|(r, line)| (r.index, line))
        .collect())
}

/// A results file as read.
struct ReadFile {
    /// Every complete line, parsed, with its text.
    records: Vec<(Outcome, String)>,
    /// When the file ends in a line that is neither terminated nor a whole record: where it
    /// starts and its length in bytes.
    torn: Option<(u64, u64)>,
    /// Whether the file ends without a newline after a whole record.
    unterminated: bool,
}

/// Every line of a results file, parsed.
fn read_file(path: &Path) -> Result<ReadFile> {
    let text = match std::fs::read(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Ok(ReadFile {
                records: Vec::new(),
                torn: None,
                unterminated: false,
            });
        }
        Err(e) => return Err(Error::read(path, e)),
    };
    // Lines are only ever written whole, newline included, in one write: bytes after the last
    // newline are a write that was cut short.
    let mut complete = text.iter().rposition(|&b| b == b'\n').map_or(0, |k| k + 1);
    let mut torn =
        (complete < text.len()).then(|| (complete as u64, (text.len() - complete) as u64));
    // Unless it is a whole record that only lacks its newline (a file written by hand).
    if torn.is_some()
        && std::str::from_utf8(&text[complete..])
            .ok()
            .is_some_and(|t| serde_json::from_str::<Outcome>(t).is_ok())
    {
        complete = text.len();
        torn = None;
    }
    let body = std::str::from_utf8(&text[..complete]).map_err(|e| Error::Format {
        path: path.to_path_buf(),
        message: format!("is not UTF-8 text ({e}): not a results file of `fruitcount eval`"),
    })?;
    let mut records = Vec::new();
    for (k, line) in body.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let record: Outcome = serde_json::from_str(line).map_err(|e| Error::Format {
            path: path.to_path_buf(),
            message: format!(
                "line {} is not a mission record of `fruitcount eval`: {e}",
                k + 1
            ),
        })?;
        records.push((record, line.to_string()));
    }
    let unterminated = torn.is_none() && text.last().is_some_and(|&b| b != b'\n');
    Ok(ReadFile {
        records,
        torn,
        unterminated,
    })
}

/// What an evaluation run is asked to do.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalSpec {
    /// Missions 0..missions.
    pub missions: u64,
    /// The evaluation seed.
    pub seed: u64,
    /// How every mission is flown (the strategy among them).
    pub settings: Settings,
}

/// The `settings` of a results line: every setting but the strategy (which has its own field),
/// or None when they are all the defaults, so that such lines are those of a plain evaluation.
pub fn settings_of_line(settings: &Settings) -> Option<serde_json::Value> {
    if settings.is_default_but_strategy() {
        return None;
    }
    let mut v = settings.to_json();
    if let Some(o) = v.as_object_mut() {
        o.remove("strategy");
    }
    Some(v)
}

/// How a line written before the organisers-like worlds names its (uniform) world:
/// `random seed N`.
const LEGACY_WORLD: &str = "random seed ";

/// A record's settings as a line written today would carry them: a line of the uniform worlds
/// from before the organisers-like ones became the default (world `random seed N`) has
/// `world = "uniform"` among them.
fn settings_as_now(r: &Outcome) -> Option<serde_json::Value> {
    if !r.world.starts_with(LEGACY_WORLD) {
        return r.settings.clone();
    }
    let mut settings = match &r.settings {
        None => Settings::with_strategy(r.strategy),
        Some(v) => match Settings::from_json(v.clone()) {
            Ok(s) => s,
            Err(_) => return r.settings.clone(),
        },
    };
    settings.world = "uniform".into();
    settings_of_line(&settings)
}

/// Checks a results file's records against the run: the same seed and strategy, no index
/// twice. Returns the indices already done.
///
/// # Errors
/// [`Error::Format`] naming the mismatch.
pub fn check_records(path: &Path, records: &[Outcome], spec: &EvalSpec) -> Result<Vec<u64>> {
    let bad = |message: String| Error::Format {
        path: path.to_path_buf(),
        message,
    };
    let want = settings_of_line(&spec.settings);
    let generator = spec.settings.generator()?;
    let mut done: Vec<u64> = Vec::with_capacity(records.len());
    for r in records {
        if r.eval_seed != spec.seed {
            return Err(bad(format!(
                "holds missions of seed {}, not {}: give another --out, or --seed {}",
                r.eval_seed, spec.seed, r.eval_seed
            )));
        }
        if r.strategy != spec.settings.strategy {
            return Err(bad(format!(
                "holds missions of strategy {}, not {}: give another --out",
                r.strategy.name(),
                spec.settings.strategy.name()
            )));
        }
        let have = settings_as_now(r);
        if have != want {
            let show = |s: &Option<serde_json::Value>| {
                s.as_ref()
                    .map_or("the defaults".to_string(), |v| v.to_string())
            };
            let hint = if r.world.starts_with(LEGACY_WORLD) {
                " (a file of the uniform worlds, the default before the organisers-like ones: \
                 resume it with --world uniform)"
            } else {
                ""
            };
            return Err(bad(format!(
                "holds missions of settings {}, not {}{hint}: give another --out",
                show(&have),
                show(&want)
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
        let world = format!("{} seed {}", generator.name(), expected.world_seed);
        let legacy = format!("{LEGACY_WORLD}{}", expected.world_seed);
        let same_world =
            r.world == world || (generator == crate::view::Generator::Uniform && r.world == legacy);
        if !same_world {
            return Err(bad(format!(
                "mission {} was flown in the world `{}`, not `{world}`: give another --out",
                r.index, r.world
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

/// A results file opened for a run: its earlier records checked against the run, and the file
/// open for appending.
#[derive(Debug)]
pub struct ResultsFile {
    path: PathBuf,
    file: std::fs::File,
    dropped: Option<u64>,
}

impl ResultsFile {
    /// Reads `path` (missing: no records), checks that its records belong to `spec` (same seed,
    /// strategy and schedule, no mission twice), and opens it for appending. An unterminated
    /// last line that is not a whole record, which a write cut short leaves, is cut off
    /// ([`ResultsFile::dropped`]), so that the file holds whole records only and that mission is
    /// flown again; a whole record lacking its newline gets one. Returns the file and the
    /// records already there.
    ///
    /// # Errors
    /// [`Error::Format`] for a foreign or damaged file; [`Error::Io`].
    pub fn open_append(path: &Path, spec: &EvalSpec) -> Result<(Self, Vec<Outcome>)> {
        let read = read_file(path)?;
        let old: Vec<Outcome> = read.records.into_iter().map(|(r, _)| r).collect();
        check_records(path, &old, spec)?;
        let file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(|e| Error::Io {
                action: "append to",
                path: path.to_path_buf(),
                source: e,
            })?;
        if let Some((complete, _)) = read.torn {
            file.set_len(complete)
                .and_then(|()| file.sync_data())
                .map_err(|e| Error::Io {
                    action: "cut the incomplete last line of",
                    path: path.to_path_buf(),
                    source: e,
                })?;
        }
        if read.unterminated {
            (&file)
                .write_all(b"\n")
                .map_err(|e| Error::write(path, e))?;
        }
        Ok((
            Self {
                path: path.to_path_buf(),
                file,
                dropped: read.torn.map(|(_, n)| n),
            },
            old,
        ))
    }

    /// Appends one record line and flushes it.
    ///
    /// # Errors
    /// [`Error::Io`].
    pub fn append(&mut self, line: &str) -> Result<()> {
        append_line(&mut self.file, &self.path, line)
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The bytes of the unterminated last line that opening cut off (a write cut short by an
    /// earlier run's end), if there was one.
    pub fn dropped(&self) -> Option<u64> {
        self.dropped
    }

    /// The warning a front end shows for [`ResultsFile::dropped`].
    pub fn dropped_warning(&self) -> Option<String> {
        self.dropped.map(|n| {
            format!(
                "{}: cut off an incomplete last line ({n} bytes), left by a run that was \
                 stopped while writing; its mission is flown again",
                self.path.display()
            )
        })
    }
}
