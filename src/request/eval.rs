//! `fruitcount eval` and `evaluate()`: many scheduled missions, their results file and tables.

use crate::error::{Error, Result};
use crate::eval::{
    self, BagSelection, Comparison, EvalSpec, Outcome, ResultsFile, Strategy, Summary,
};
use std::path::{Path, PathBuf};

/// An evaluation as asked for.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalRequest {
    /// Missions 0..missions of the seed.
    pub missions: u64,
    /// The evaluation seed.
    pub seed: u64,
    /// Threads (None: all cores).
    pub jobs: Option<usize>,
    /// `default` or `paper`.
    pub strategy: String,
    /// The other knobs (`--settings FILE.toml`, Python's `settings=`); `strategy` above wins
    /// over theirs when it is not the default, as `--strategy` does.
    pub settings: Option<crate::settings::Settings>,
    /// `key=value` items over the settings (`--set`).
    pub set: Vec<String>,
    /// A fault profile (TOML) for every mission, before the `set` items.
    pub faults: Option<PathBuf>,
    /// Faults over it (`--fault frame_drop=0.02`), before the `set` items.
    pub fault: Vec<String>,
    /// A camera for every mission (a shipped profile or a file), before the `set` items.
    pub camera: Option<String>,
    /// How every mission's world is made (`organisers`, `uniform` or a generator file), before
    /// the `set` items.
    pub world: Option<String>,
    /// The results file (JSON lines), appended to and resumed from.
    pub out: Option<PathBuf>,
    /// Write the figures (PNG) into this folder.
    pub plots: Option<PathBuf>,
    /// Record missions as ROS 2 bags into this existing folder.
    pub record_dir: Option<PathBuf>,
    /// Which missions `record_dir` records (`0,7,10-19`; None: all).
    pub record_missions: Option<String>,
}

impl Default for EvalRequest {
    fn default() -> Self {
        Self {
            missions: 0,
            seed: 0,
            jobs: None,
            strategy: Strategy::Default.name().into(),
            settings: None,
            camera: None,
            world: None,
            set: Vec::new(),
            faults: None,
            fault: Vec::new(),
            out: None,
            plots: None,
            record_dir: None,
            record_missions: None,
        }
    }
}

/// A validated evaluation, ready to fly.
#[derive(Debug)]
pub struct EvalJob {
    /// What is flown.
    pub spec: EvalSpec,
    /// Missions already in the results file, within this run's range (sorted by index).
    pub done: Vec<Outcome>,
    out: Option<ResultsFile>,
    recording: Option<BagSelection>,
    plots: Option<PathBuf>,
    pool: rayon::ThreadPool,
}

/// One finished mission, as it arrives.
#[derive(Debug)]
pub struct Progress<'a> {
    /// Missions finished in this run so far, this one included.
    pub flown: u64,
    /// Missions this run flies.
    pub todo: u64,
    /// Mean total score over every mission so far (earlier ones included).
    pub mean_total: f64,
    /// The mission's record line, as written to the results file.
    pub line: &'a str,
    /// The mission's record.
    pub record: &'a Outcome,
}

/// A finished evaluation.
#[derive(Debug)]
pub struct EvalDone {
    /// Every mission of the run's range, by index (earlier and new).
    pub records: Vec<Outcome>,
    /// The record lines of the missions flown in this run, by index.
    pub lines: Vec<(u64, String)>,
    /// The tables.
    pub summary: Summary,
    /// Missions flown in this run.
    pub flown: u64,
    /// Missions found in the results file and not flown again.
    pub skipped: u64,
    /// Wall time, seconds.
    pub wall_s: f64,
    /// Threads used.
    pub threads: usize,
    /// The figures written.
    pub figures: Vec<PathBuf>,
}

impl EvalDone {
    /// The line under the tables: missions, time, threads, strategy, seed.
    pub fn footer(&self, spec: &EvalSpec) -> String {
        format!(
            "flew {} missions in {:.1} s on {} threads ({:.2} s per mission); strategy {}, seed {}\n",
            self.flown,
            self.wall_s,
            self.threads,
            self.wall_s / (self.flown.max(1) as f64),
            spec.settings.strategy.name(),
            spec.seed
        )
    }
}

impl EvalRequest {
    /// Applies every rule and opens the results file.
    ///
    /// # Errors
    /// [`Error::Usage`]: no mission, no thread, an unknown strategy, a bad or out-of-range
    /// mission list; [`Error::Io`] for a figures or recording folder that cannot be written;
    /// the results file's errors ([`ResultsFile::open_append`]).
    pub fn validate(&self) -> Result<EvalJob> {
        let missions = self.missions;
        if missions == 0 {
            return Err(Error::Usage(
                "the number of missions must be at least 1".into(),
            ));
        }
        let strategy: Strategy = self.strategy.parse()?;
        if self.jobs == Some(0) {
            return Err(Error::Usage(
                "the number of threads must be at least 1".into(),
            ));
        }
        if let Some(dir) = &self.plots {
            super::check_writable_dir(dir)?;
        }
        let recording = match &self.record_dir {
            Some(dir) => Some(recording(dir, self.record_missions.as_deref(), missions)?),
            None if self.record_missions.is_some() => {
                return Err(Error::Usage(
                    "a list of missions to record needs a folder to record into".into(),
                ));
            }
            None => None,
        };
        let mut settings = self.settings.clone().unwrap_or_default();
        if strategy != Strategy::Default || self.settings.is_none() {
            settings.strategy = strategy;
        }
        if let Some(name) = &self.camera {
            settings.set_camera(&crate::cameras::profile(name)?)?;
        }
        if let Some(name) = &self.world {
            settings.set_generator(&crate::view::Generator::named(name)?)?;
        }
        if let Some(path) = &self.faults {
            settings.faults = fruitcount_sim::Faults::load(path)?;
        }
        for item in &self.fault {
            settings.faults.set(item)?;
        }
        settings.set_all(&self.set)?;
        settings.validate()?;
        let spec = EvalSpec {
            missions,
            seed: self.seed,
            settings,
        };
        let (out, mut done) = match &self.out {
            Some(path) => {
                let (file, old) = ResultsFile::open_append(path, &spec)?;
                (Some(file), old)
            }
            None => (None, Vec::new()),
        };
        // Missions beyond this run's range stay in the file but out of its tables.
        done.retain(|r| r.index < missions);
        done.sort_by_key(|r| r.index);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(self.jobs.unwrap_or(0))
            .build()
            .map_err(Error::internal)?;
        Ok(EvalJob {
            spec,
            done,
            out,
            recording,
            plots: self.plots.clone(),
            pool,
        })
    }
}

/// The recording choice of an evaluation: an existing folder, and the missions it records.
fn recording(dir: &Path, only: Option<&str>, missions: u64) -> Result<BagSelection> {
    if !dir.is_dir() {
        return Err(Error::Io {
            action: "record into",
            path: dir.to_path_buf(),
            source: std::io::Error::new(
                std::io::ErrorKind::NotFound,
                "no such folder (create it first)",
            ),
        });
    }
    let only = only.map(eval::parse_indices).transpose()?;
    if let Some(i) = only
        .as_ref()
        .and_then(|v| v.iter().find(|&&i| i >= missions))
    {
        return Err(Error::Usage(format!(
            "--record-missions: mission {i} is not among the {missions} missions (0..{})",
            missions - 1
        )));
    }
    Ok(BagSelection {
        dir: dir.to_path_buf(),
        only,
    })
}

impl EvalJob {
    /// Missions this run flies (those not already in the results file).
    pub fn todo(&self) -> u64 {
        self.spec.missions - self.done.len() as u64
    }

    /// The results file's warning, when opening it cut off the incomplete last line of a run
    /// that was stopped while writing ([`ResultsFile::dropped_warning`]).
    pub fn resume_warning(&self) -> Option<String> {
        self.out.as_ref().and_then(ResultsFile::dropped_warning)
    }

    /// Flies the missions not yet done on the job's threads, appending each to the results file
    /// as it finishes and telling `progress`; then the tables and the figures.
    ///
    /// # Errors
    /// The first mission or write failure (the missions already appended stay appended, so a
    /// later run resumes after them).
    pub fn run(mut self, progress: &mut (dyn FnMut(&Progress<'_>) + Send)) -> Result<EvalDone> {
        let done_idx: Vec<u64> = self.done.iter().map(|r| r.index).collect();
        let todo = self.todo();
        let mut sum: f64 = self.done.iter().map(|r| r.points.total).sum();
        let mut count = self.done.len();
        let mut new: Vec<Outcome> = Vec::new();
        let mut lines: Vec<(u64, String)> = Vec::new();
        let started = std::time::Instant::now();
        let out = &mut self.out;
        let mut sink = |line: &str, record: &Outcome| -> Result<()> {
            if let Some(f) = out.as_mut() {
                f.append(line)?;
            }
            sum += record.points.total;
            count += 1;
            new.push(record.clone());
            lines.push((record.index, line.to_string()));
            progress(&Progress {
                flown: new.len() as u64,
                todo,
                mean_total: sum / count as f64,
                line,
                record,
            });
            Ok(())
        };
        let (spec, recording) = (&self.spec, self.recording.as_ref());
        self.pool
            .install(|| eval::run_recorded(spec, &done_idx, recording, &mut sink))?;
        let wall_s = started.elapsed().as_secs_f64();
        let mut records = std::mem::take(&mut self.done);
        records.extend(new);
        records.sort_by_key(|r| r.index);
        lines.sort_by_key(|l| l.0);
        let summary = Summary::of(&records)?;
        let figures = match &self.plots {
            Some(dir) => crate::figure::write_eval_figures(dir, &records)?,
            None => Vec::new(),
        };
        Ok(EvalDone {
            flown: lines.len() as u64,
            skipped: done_idx.len() as u64,
            records,
            lines,
            summary,
            wall_s,
            threads: self.pool.current_num_threads(),
            figures,
        })
    }
}

/// The tables of existing results files.
#[derive(Debug)]
pub enum Summarized {
    /// One file: its tables.
    One(Summary),
    /// Several: each file's tables, and how each fares against the first.
    Many {
        /// The files, as given.
        names: Vec<String>,
        /// Their tables.
        summaries: Vec<Summary>,
        /// Each file after the first against the first.
        against_first: Vec<Comparison>,
    },
}

impl Summarized {
    /// As `eval --summarize --json` prints it.
    pub fn to_json(&self) -> Result<String> {
        match self {
            Summarized::One(s) => crate::to_json(s),
            Summarized::Many {
                names,
                summaries,
                against_first,
            } => crate::to_json(&serde_json::json!({
                "files": names,
                "summaries": summaries,
                "against_first": against_first,
            })),
        }
    }

    /// The text tables.
    pub fn text(&self) -> String {
        match self {
            Summarized::One(s) => s.text(),
            Summarized::Many {
                names,
                summaries,
                against_first,
            } => eval::comparison_text(names, summaries, against_first),
        }
    }
}

/// The tables of the results files `paths` (no mission is flown); with `plots`, the figures of
/// the one file.
///
/// # Errors
/// [`Error::Usage`]: no file, a missing or empty file, figures of several files; the files'
/// format errors.
pub fn summarize(paths: &[PathBuf], plots: Option<&Path>) -> Result<(Summarized, Vec<PathBuf>)> {
    if paths.is_empty() {
        return Err(Error::Usage("no results file to summarize".into()));
    }
    let mut all = Vec::with_capacity(paths.len());
    for path in paths {
        if !path.exists() {
            return Err(Error::Usage(format!(
                "{}: no such results file",
                path.display()
            )));
        }
        let records = eval::read_records(path)?;
        if records.is_empty() {
            return Err(Error::Usage(format!(
                "{}: holds no mission",
                path.display()
            )));
        }
        all.push(records);
    }
    if plots.is_some() && paths.len() > 1 {
        return Err(Error::Usage(
            "--plots draws one results file: give one with --summarize".into(),
        ));
    }
    if let Some(dir) = plots {
        super::check_writable_dir(dir)?;
    }
    if paths.len() == 1 {
        let s = Summary::of(&all[0])?;
        let figures = match plots {
            Some(dir) => crate::figure::write_eval_figures(dir, &all[0])?,
            None => Vec::new(),
        };
        return Ok((Summarized::One(s), figures));
    }
    let summaries = all
        .iter()
        .map(|r| Summary::of(r))
        .collect::<Result<Vec<_>>>()?;
    let against_first = all[1..]
        .iter()
        .map(|b| Comparison::of(&all[0], b))
        .collect();
    let many = Summarized::Many {
        names: paths.iter().map(|p| p.display().to_string()).collect(),
        summaries,
        against_first,
    };
    Ok((many, Vec::new()))
}
