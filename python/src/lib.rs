//! `mcaa._mcaa`: the Rust half of the Python package `mcaa` (docs/PYTHON.md).
//!
//! The package's Python half (`python/mcaa/`) builds PettingZoo's and the vectorised API on
//! these classes; what lives here is what must be the Rust code's own bits:
//! - [`Batch`]: `env_sim::EnvBatch` with its buffers shown to numpy as views, no copies;
//! - [`Script`]: the built-in teams (`random`, `greedy`, `greedy-basic`, `oracle`) acting on
//!   a batch, as `mcaa simulate --policy` plays them;
//! - [`TeamBundle`] and [`Controller`]: a frozen team, agent by agent as the ROS agent node
//!   runs it, or over a whole batch as `simulate --bundle` does;
//! - [`Mcaa`]: the learner, stepped, checkpointed and resumed.
//!
//! Every long call (stepping a batch, an ecological step) lets go of the GIL.

mod batch;
mod bundle;
mod learn;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

pub use batch::{Batch, Script};
pub use bundle::{Controller, TeamBundle};
pub use learn::{Mcaa, experiment, run_work, train, work_version};

/// An error of the Rust side as Python's `ValueError`, its causes joined after the message.
pub(crate) fn value_error(e: impl std::error::Error) -> PyErr {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        let c_text = c.to_string();
        if !text.contains(&c_text) {
            text.push_str(": ");
            text.push_str(&c_text);
        }
        cause = c.source();
    }
    PyValueError::new_err(text)
}

/// The species by name (`rover`, `drone`, `comms`), or a `ValueError` naming the choices.
pub(crate) fn species(name: &str) -> PyResult<env_sim::Species> {
    env_sim::Species::from_name(name).ok_or_else(|| {
        PyValueError::new_err(format!("`{name}` is no species (rover, drone, comms)"))
    })
}

/// The scenario (a preset's name or a TOML file) and its 1-based `stage`.
pub(crate) fn load_stage(name: &str, stage: usize) -> PyResult<env_sim::Scenario> {
    let full = env_sim::Scenario::load(name).map_err(value_error)?;
    if stage == 0 {
        return Err(PyValueError::new_err("stage counts from 1"));
    }
    full.stage(stage - 1).map_err(value_error)
}

/// The built-in scenarios' names.
#[pyfunction]
fn presets() -> Vec<&'static str> {
    env_sim::Scenario::presets().collect()
}

/// A scenario (preset or TOML file) as TOML, all of its fields written out.
#[pyfunction]
fn scenario_toml(name: &str) -> PyResult<String> {
    Ok(env_sim::Scenario::load(name)
        .map_err(value_error)?
        .to_toml())
}

/// How many stages a scenario has (1 for an unstaged one).
#[pyfunction]
fn stage_count(name: &str) -> PyResult<usize> {
    Ok(env_sim::Scenario::load(name)
        .map_err(value_error)?
        .stage_count())
}

/// The seed of episode `i` of a run started with `run_seed`, as `mcaa simulate` numbers them.
#[pyfunction]
fn episode_seed(run_seed: u64, i: u64) -> u64 {
    env_sim::episode_seed(run_seed, i)
}

#[pymodule]
fn _mcaa(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<Batch>()?;
    m.add_class::<Script>()?;
    m.add_class::<TeamBundle>()?;
    m.add_class::<Controller>()?;
    m.add_class::<Mcaa>()?;
    m.add_function(wrap_pyfunction!(train, m)?)?;
    m.add_function(wrap_pyfunction!(experiment, m)?)?;
    m.add_function(wrap_pyfunction!(run_work, m)?)?;
    m.add_function(wrap_pyfunction!(work_version, m)?)?;
    m.add_function(wrap_pyfunction!(presets, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_toml, m)?)?;
    m.add_function(wrap_pyfunction!(stage_count, m)?)?;
    m.add_function(wrap_pyfunction!(episode_seed, m)?)?;
    Ok(())
}
