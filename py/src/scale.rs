//! Evaluations at scale from Python: the pure mission task an executor runs
//! (`fly_scheduled`), the results file the caller's process appends to (`ResultsLog`), and the
//! tables of record lines (`summarize_lines`). `fruitcount.evaluate` and `fruitcount.sweep`
//! (Python, `fruitcount/_scale.py`) drive them over any `concurrent.futures.Executor` or a
//! `dask.distributed.Client`.

use crate::error::Result;
use fruitcount::eval::{self, EvalSpec, Outcome, ResultsFile, Summary};
use fruitcount::settings::Settings;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

/// `settings=` (None, a dict or a JSON text) over the defaults, with `strategy` (None: the
/// settings' own).
pub(crate) fn settings_of(
    settings: Option<&Bound<'_, PyAny>>,
    strategy: Option<&str>,
) -> Result<Settings> {
    let mut s = match settings.filter(|o| !o.is_none()) {
        None => Settings::default(),
        Some(obj) => {
            let text: String = if obj.is_instance_of::<PyString>() {
                obj.extract()?
            } else if obj.is_instance_of::<PyDict>() {
                obj.py()
                    .import("json")?
                    .call_method1("dumps", (obj,))?
                    .extract()?
            } else {
                return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                    "settings: expected None or a dict, got {}",
                    crate::arrays::type_name(obj)
                ))
                .into());
            };
            let v: serde_json::Value = serde_json::from_str(&text)
                .map_err(|e| fruitcount::Error::Usage(format!("settings: {e}")))?;
            Settings::from_json(v)?
        }
    };
    if let Some(name) = strategy {
        s.strategy = name.parse()?;
    }
    Ok(s)
}

// py-doc: fly_scheduled
/// Fly mission ``index`` of evaluation seed ``seed`` with ``settings``: the pure task an
/// executor runs (a thread, a process, a Dask worker; the GIL is released).
///
/// Args:
///     seed: the evaluation seed.
///     index: the mission's index in it.
///     settings: the settings of ``fruitcount.evaluate`` (None: the defaults).
///
/// Returns:
///     The mission's record line (JSON, no newline): byte for byte the line
///     ``fruitcount eval`` writes for the same seed, index and settings.
///
/// Raises:
///     ValueError: invalid settings.
///
/// Example:
///     >>> json.loads(fruitcount.fly_scheduled(1, 0))["index"]
///     0
#[pyfunction]
#[pyo3(signature = (seed, index, settings = None))]
pub(crate) fn fly_scheduled(
    py: Python<'_>,
    seed: u64,
    index: u64,
    settings: Option<&Bound<'_, PyAny>>,
) -> Result<String> {
    let settings = settings_of(settings, None)?;
    let (line, _) = py.detach(|| one_core(|| eval::fly_scheduled(seed, index, &settings)))??;
    Ok(line)
}

/// Runs `f` on a one-thread rayon pool of the calling thread: a task is one mission on one
/// core, so a worker of N single-threaded processes (or an executor of N threads) flies N
/// missions on N cores instead of each mission's frames spreading over every core.
fn one_core<R: Send>(f: impl FnOnce() -> R + Send) -> fruitcount::Result<R> {
    thread_local! {
        static POOL: std::cell::OnceCell<Option<rayon::ThreadPool>> = const { std::cell::OnceCell::new() };
    }
    POOL.with(|cell| {
        let pool = cell.get_or_init(|| rayon::ThreadPoolBuilder::new().num_threads(1).build().ok());
        match pool {
            Some(p) => Ok(p.install(f)),
            None => Err(fruitcount::Error::internal(
                "cannot start a one-thread pool",
            )),
        }
    })
}

// py-doc: ResultsLog
/// A results file opened for an evaluation, appended to by the caller's process: its
/// earlier lines checked against the run (the same seed and settings, the same schedule, no
/// mission twice; a foreign file is refused, never truncated). An unterminated last line,
/// left by a run stopped while writing, is cut off and its mission flown again (``warning``).
///
/// ``ResultsLog(path, n, seed, settings=None)``; a missing file is created.
#[pyclass(module = "fruitcount")]
pub(crate) struct ResultsLog {
    file: ResultsFile,
    done: Vec<u64>,
}

#[pymethods]
impl ResultsLog {
    #[new]
    #[pyo3(signature = (path, n, seed, settings = None))]
    fn new(
        path: std::path::PathBuf,
        n: u64,
        seed: u64,
        settings: Option<&Bound<'_, PyAny>>,
    ) -> Result<Self> {
        let spec = EvalSpec {
            missions: n,
            seed,
            settings: settings_of(settings, None)?,
        };
        let (file, old) = ResultsFile::open_append(&path, &spec)?;
        let mut done: Vec<u64> = old.iter().map(|r| r.index).filter(|&i| i < n).collect();
        done.sort_unstable();
        Ok(Self { file, done })
    }

    // py-doc: ResultsLog.done
    /// The missions of 0..n already in the file, and those appended since.
    #[getter]
    fn done(&self) -> Vec<u64> {
        self.done.clone()
    }

    // py-doc: ResultsLog.warning
    /// When opening cut off the incomplete last line of a run stopped while writing: a
    /// sentence saying so (that mission is flown again); else None.
    #[getter]
    fn warning(&self) -> Option<String> {
        self.file.dropped_warning()
    }

    // py-doc: ResultsLog.append
    /// Append one record line (as ``fly_scheduled`` returns it) and flush it.
    fn append(&mut self, line: &str) -> Result<()> {
        let outcome = outcome_of(line)?;
        self.file.append(line)?;
        self.done.push(outcome.index);
        Ok(())
    }

    // py-doc: ResultsLog.lines
    /// Every line of the file with its mission index, in file order.
    fn lines(&self) -> Result<Vec<(u64, String)>> {
        Ok(eval::read_lines(self.file.path())?)
    }

    // py-doc: ResultsLog.summary
    /// Tables 1 and 2 of the file's missions 0..n (as ``summarize_lines``), read without
    /// keeping the lines; None when it has none.
    fn summary<'py>(&self, py: Python<'py>, n: u64) -> Result<Bound<'py, PyAny>> {
        let mut records = eval::read_records(self.file.path())?;
        records.retain(|r| r.index < n);
        records.sort_by_key(|r| r.index);
        summary_or_none(py, &records)
    }
}

/// The summary of `records` as a dict, with `text`; None without records.
fn summary_or_none<'py>(py: Python<'py>, records: &[Outcome]) -> Result<Bound<'py, PyAny>> {
    if records.is_empty() {
        return Ok(py.None().into_bound(py));
    }
    summary_dict(py, &Summary::of(records)?)
}

/// `summary` as a dict, with `text` (the tables as `fruitcount eval` prints them).
fn summary_dict<'py>(py: Python<'py>, summary: &Summary) -> Result<Bound<'py, PyAny>> {
    let d = crate::convert::loads(py, &fruitcount::to_json(summary)?)?;
    d.set_item("text", summary.text())?;
    Ok(d)
}

// py-doc: Tally
/// Tables 1 and 2 of record lines added one at a time: each line is kept as the few
/// numbers the tables need, not as text, so a long run's memory stays small.
#[pyclass(module = "fruitcount")]
#[derive(Default)]
pub(crate) struct Tally {
    records: Vec<Outcome>,
}

#[pymethods]
impl Tally {
    #[new]
    fn new() -> Self {
        Self::default()
    }

    // py-doc: Tally.add
    /// Add one record line.
    fn add(&mut self, line: &str) -> Result<()> {
        let outcome = outcome_of(line)?;
        self.records.push(outcome);
        Ok(())
    }

    // py-doc: Tally.summary
    /// The tables so far (as ``summarize_lines``); None before the first line.
    fn summary<'py>(&mut self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        self.records.sort_by_key(|r| r.index);
        summary_or_none(py, &self.records)
    }
}

// py-doc: summarize_lines
/// Tables 1 and 2 of record lines: the summary ``fruitcount eval --json`` prints, plus
/// ``text``, the tables as ``fruitcount eval`` prints them.
///
/// Raises:
///     ValueError: a line that is not a record, or no line.
#[pyfunction]
pub(crate) fn summarize_lines<'py>(
    py: Python<'py>,
    lines: Vec<String>,
) -> Result<Bound<'py, PyAny>> {
    let records: Vec<Outcome> = lines
        .iter()
        .map(|l| outcome_of(l))
        .collect::<fruitcount::Result<_>>()?;
    summary_dict(py, &Summary::of(&records)?)
}

/// A record line, read back.
fn outcome_of(line: &str) -> fruitcount::Result<Outcome> {
    serde_json::from_str(line)
        .map_err(|e| fruitcount::Error::Usage(format!("not a record line: {e}")))
}

// py-doc: check_settings
/// The settings, checked, with every key (defaults filled in).
///
/// Raises:
///     ValueError: an unknown key, a value of the wrong type or out of range.
///
/// Example:
///     >>> fruitcount.check_settings({"pass_speed": 1.0})["standoff"]
///     3.0
#[pyfunction]
#[pyo3(signature = (settings = None))]
pub(crate) fn check_settings<'py>(
    py: Python<'py>,
    settings: Option<&Bound<'py, PyAny>>,
) -> Result<Bound<'py, PyAny>> {
    let s = settings_of(settings, None)?;
    crate::convert::loads(py, &fruitcount::to_json(&s.to_json())?)
}

// py-doc: sweep_figure
/// Draw a sweep's figure as PNG: per line (label, points), the mean total score against a
/// setting's value with its 95 % interval as error bars; points are (value, mean, half-width).
///
/// Raises:
///     ValueError: no point.
///     OSError: an unwritable path.
#[pyfunction]
pub(crate) fn sweep_figure(
    py: Python<'_>,
    path: std::path::PathBuf,
    title: String,
    x_label: String,
    series: Vec<fruitcount::figure::SweepSeries>,
) -> Result<()> {
    py.detach(|| -> fruitcount::Result<()> {
        let svg = fruitcount::figure::sweep_chart(&title, &x_label, &series)?;
        fruitcount::figure::write_png(&path, &svg)
    })?;
    Ok(())
}
