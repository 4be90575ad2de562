//! `fruitcount._fruitcount`: the Python face of fruitcount, a thin layer over the Rust crates.
//!
//! One file per domain: `detect` (frames), `world` (the simulated greenhouse),
//! `planning` (routes), `mission` (missions and evaluations), `replay` (ROS 2
//! recordings), `node` (the live ROS 2 counter), `serve` (the served world and the strategy's stack), `calibrate` (labelled photos). Arrays are checked in `arrays`; the library's errors become Python
//! exceptions in `error`, in one place. Every rule on argument values lives in the library's
//! requests (`fruitcount::request`), shared with the command line; the computation runs with
//! the GIL released.
//!
//! The docstrings are those of the type stub (`python/fruitcount/_fruitcount.pyi`), written
//! into the `///` comments below each `// py-doc: NAME` line by `scripts/sync_py_docs.py`; a
//! test (`py/tests/test_docs.py`) fails when the two differ.

mod arrays;
mod calibrate;
mod convert;
mod detect;
mod error;
mod mission;
mod node;
mod planning;
mod replay;
mod scale;
mod serve;
mod world;

use pyo3::prelude::*;

/// The Python module.
#[pymodule]
fn _fruitcount(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<detect::Detection>()?;
    m.add_class::<detect::FrameResult>()?;
    m.add_class::<world::RenderedView>()?;
    m.add_class::<mission::MissionResult>()?;
    m.add_function(wrap_pyfunction!(detect::count_fruits, m)?)?;
    m.add_function(wrap_pyfunction!(detect::count_fruits_batch, m)?)?;
    m.add_function(wrap_pyfunction!(detect::default_params, m)?)?;
    m.add_function(wrap_pyfunction!(detect::simd_path, m)?)?;
    m.add_function(wrap_pyfunction!(world::render_bed, m)?)?;
    m.add_function(wrap_pyfunction!(world::scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(planning::solve_tsp, m)?)?;
    m.add_function(wrap_pyfunction!(planning::parametrize_path, m)?)?;
    m.add_function(wrap_pyfunction!(planning::plan_mission, m)?)?;
    m.add_function(wrap_pyfunction!(mission::run_mission, m)?)?;
    m.add_function(wrap_pyfunction!(mission::evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(replay::replay, m)?)?;
    m.add_class::<node::Node>()?;
    m.add_class::<serve::Sim>()?;
    m.add_class::<serve::Stack>()?;
    m.add_function(wrap_pyfunction!(calibrate::calibrate, m)?)?;
    m.add_class::<scale::ResultsLog>()?;
    m.add_class::<scale::Tally>()?;
    m.add_function(wrap_pyfunction!(scale::fly_scheduled, m)?)?;
    m.add_function(wrap_pyfunction!(scale::summarize_lines, m)?)?;
    m.add_function(wrap_pyfunction!(scale::check_settings, m)?)?;
    m.add_function(wrap_pyfunction!(scale::sweep_figure, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
