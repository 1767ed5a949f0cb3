//! The learner from Python: a run stepped by hand ([`Mcaa`]), or a whole `mcaa train` run
//! ([`train`]), with the checkpoint and resume the command line has.

use crate::bundle::TeamBundle;
use crate::value_error;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList};
use std::path::PathBuf;

/// A JSON value as the Python value `json.loads` would give.
pub(crate) fn json_to_py<'py>(
    py: Python<'py>,
    v: &serde_json::Value,
) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => match (n.as_i64(), n.as_u64()) {
            (Some(i), _) => i.into_pyobject(py)?.into_any(),
            (None, Some(u)) => u.into_pyobject(py)?.into_any(),
            _ => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(a) => {
            let l = PyList::empty(py);
            for x in a {
                l.append(json_to_py(py, x)?)?;
            }
            l.into_any()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, json_to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

fn metrics_dict<'py>(py: Python<'py>, m: &learner::Metrics) -> PyResult<Bound<'py, PyAny>> {
    json_to_py(py, &serde_json::to_value(m).map_err(value_error)?)
}

/// The training config: the defaults, a TOML file's path, or TOML text (any text holding a
/// newline or an `=`).
fn config(config: Option<&str>) -> PyResult<learner::TrainConfig> {
    match config {
        None => Ok(learner::TrainConfig::default()),
        Some(text) if text.contains('\n') || text.contains('=') => {
            learner::TrainConfig::from_toml(text, "config").map_err(value_error)
        }
        Some(path) => learner::TrainConfig::load(path.as_ref()).map_err(value_error),
    }
}

/// An MCAA run (docs/LEARNER.md), one ecological step a `step()` call; results are the same
/// for any thread count.
#[pyclass(module = "mcaa._mcaa")]
pub struct Mcaa {
    run: learner::Mcaa,
}

#[pymethods]
impl Mcaa {
    /// A fresh run of `scenario` (a preset or a TOML file) under `config` (a TOML file's path or
    /// TOML text; the defaults when absent), seeded by `seed`, on `threads` threads (the
    /// available cores when absent).
    #[new]
    #[pyo3(signature = (scenario, config = None, seed = 0, threads = None))]
    fn new(
        scenario: &str,
        config: Option<&str>,
        seed: u64,
        threads: Option<usize>,
    ) -> PyResult<Mcaa> {
        let scenario = env_sim::Scenario::load(scenario).map_err(value_error)?;
        let cfg = self::config(config)?;
        let threads = threads.unwrap_or_else(learner::available_threads);
        if threads == 0 {
            return Err(PyValueError::new_err("threads must be at least 1"));
        }
        Ok(Mcaa {
            run: learner::Mcaa::new(&scenario, cfg, seed, threads).map_err(value_error)?,
        })
    }

    /// One ecological step, without the GIL: its metrics (the row `metrics.csv` gets). With
    /// `executor`, the step's islands candidates and mainland team evaluations go to it as
    /// work items (`mcaa.ray.RayExecutor`, or any object with `run(context, items)` returning
    /// one result per item, in order, and `parallelism`); the result is the same bit for bit.
    #[pyo3(signature = (executor = None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        executor: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let run = &mut self.run;
        let m = match executor {
            None => py.detach(|| run.step(|_| {})),
            Some(e) => {
                let parallelism: usize = e.getattr("parallelism")?.extract()?;
                let exec = PyExecutor {
                    executor: e.unbind(),
                    parallelism,
                };
                py.detach(|| run.step_on(&exec, |_| {}))
            }
        }
        .map_err(value_error)?;
        metrics_dict(py, &m)
    }

    /// Writes the whole run to `path` (atomically), as `mcaa train` checkpoints it.
    fn save_checkpoint(&self, path: PathBuf) -> PyResult<()> {
        self.run.save_checkpoint(&path).map_err(value_error)
    }

    /// The run a checkpoint holds (of `mcaa train` or `save_checkpoint`), on `threads` threads.
    #[staticmethod]
    #[pyo3(signature = (path, threads = None))]
    fn load_checkpoint(path: PathBuf, threads: Option<usize>) -> PyResult<Mcaa> {
        let mut run = learner::Mcaa::load_checkpoint(&path).map_err(value_error)?;
        if let Some(t) = threads {
            run.threads = t.max(1);
        }
        Ok(Mcaa { run })
    }

    /// The checkpoint's bytes: the run, serialised as `save_checkpoint` writes it; with
    /// `wall_clock = False`, its wall-clock readings zeroed, which is what a seeded run
    /// reproduces bit for bit whatever its threads or executor.
    #[pyo3(signature = (wall_clock = true))]
    fn checkpoint_bytes(&self, wall_clock: bool) -> PyResult<Vec<u8>> {
        if wall_clock {
            serde_json::to_vec(&self.run).map_err(value_error)
        } else {
            serde_json::to_vec(&self.run.learned_state()).map_err(value_error)
        }
    }

    /// The best team so far as a bundle, or None before the first step.
    fn best_bundle(&self) -> PyResult<Option<TeamBundle>> {
        Ok(self
            .run
            .best_bundle()
            .map_err(value_error)?
            .map(TeamBundle::wrap))
    }

    /// Ecological steps done.
    #[getter]
    fn iteration(&self) -> usize {
        self.run.iteration
    }

    /// mu, the team composition: a probability per species (rovers, drones, comms).
    #[getter]
    fn mu(&self) -> Vec<f64> {
        self.run.mu()
    }

    /// Every step's metrics so far.
    #[getter]
    fn history<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyAny>>> {
        self.run
            .history
            .iter()
            .map(|m| metrics_dict(py, m))
            .collect()
    }

    #[getter]
    fn run_id(&self) -> String {
        self.run.run_id.clone()
    }
}

/// A Python object that runs work items: `run(context: bytes, items: list[bytes]) -> list[bytes]`;
/// with a true `takes_pool`, `run(context, items, pool: list[bytes])`, the context without its
/// pool and the pool's policies each apart (so that the executor may keep them by content).
struct PyExecutor {
    executor: Py<PyAny>,
    parallelism: usize,
}

impl learner::Executor for PyExecutor {
    fn run(
        &self,
        ctx: &learner::WorkContext,
        items: Vec<learner::WorkItem>,
    ) -> Result<Vec<learner::WorkResult>, learner::WorkError> {
        let sent: Vec<Vec<u8>> = items.iter().map(learner::WorkItem::to_bytes).collect();
        let n = sent.len();
        let back: Vec<Vec<u8>> = Python::attach(|py| {
            let ex = self.executor.bind(py);
            let items: Vec<Bound<'_, PyBytes>> = sent.iter().map(|b| PyBytes::new(py, b)).collect();
            let takes_pool = ex
                .getattr("takes_pool")
                .and_then(|v| v.is_truthy())
                .unwrap_or(false);
            if takes_pool {
                let (context, pool) = ctx.to_split_bytes();
                let pool: Vec<Bound<'_, PyBytes>> =
                    pool.iter().map(|b| PyBytes::new(py, b)).collect();
                ex.call_method1("run", (PyBytes::new(py, &context), items, pool))?
                    .extract::<Vec<Vec<u8>>>()
            } else {
                ex.call_method1("run", (PyBytes::new(py, &ctx.to_bytes()), items))?
                    .extract::<Vec<Vec<u8>>>()
            }
        })
        .map_err(|e| learner::WorkError::Executor(e.to_string()))?;
        if back.len() != n {
            return Err(learner::WorkError::Executor(format!(
                "{n} items sent, {} results back",
                back.len()
            )));
        }
        back.iter()
            .map(|b| learner::WorkResult::from_bytes(b))
            .collect()
    }

    fn parallelism(&self) -> usize {
        self.parallelism.max(1)
    }
}

/// Runs one work item (bytes) under its context (bytes), without the GIL: what a worker of a
/// remote executor calls; `pool`, the pool's policies when the context came without them.
/// Refuses a context of another mcaa version.
#[pyfunction]
#[pyo3(signature = (context, item, pool = None))]
pub fn run_work<'py>(
    py: Python<'py>,
    context: &[u8],
    item: &[u8],
    pool: Option<Vec<Vec<u8>>>,
) -> PyResult<Bound<'py, PyBytes>> {
    let (context, item, pool) = (context.to_vec(), item.to_vec(), pool.unwrap_or_default());
    let out = py
        .detach(move || {
            let pool: Vec<&[u8]> = pool.iter().map(Vec::as_slice).collect();
            learner::work::run_pooled_bytes(&context, &pool, &item)
        })
        .map_err(value_error)?;
    Ok(PyBytes::new(py, &out))
}

/// The version driver and workers must share to exchange work.
#[pyfunction]
pub fn work_version() -> &'static str {
    learner::WORK_VERSION
}

/// `mcaa experiment ARGS...` (the arguments after `experiment`), run in this process with the
/// command's own code: the same checks, runs, files and summary. `mcaa.ray.experiment` runs its
/// shards through it on the workers.
#[pyfunction]
pub fn experiment(py: Python<'_>, args: Vec<String>) -> PyResult<()> {
    py.detach(|| mcaa::experiment(&args))
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(format!("{e:#}")))
}

/// A whole `mcaa train` run into `out`: its checkpoint, metrics, plots and bundle there, to
/// `iterations` ecological steps in all, or resumed from `out`'s checkpoint (`resume`), as the
/// command line does it. Returns every step's metrics of this call.
// Python's keyword arguments, one a `train` flag.
#[allow(clippy::too_many_arguments)]
#[pyfunction]
#[pyo3(signature = (scenario, out, iterations, config = None, seed = None, threads = None, resume = false))]
pub fn train<'py>(
    py: Python<'py>,
    scenario: &str,
    out: PathBuf,
    iterations: usize,
    config: Option<PathBuf>,
    seed: Option<u64>,
    threads: Option<usize>,
    resume: bool,
) -> PyResult<Vec<Bound<'py, PyAny>>> {
    let mut opts = learner::RunOptions::new(scenario, out);
    opts.iterations = Some(iterations);
    opts.config = config;
    opts.seed = seed;
    opts.threads = threads;
    opts.resume = resume;
    let mut steps = Vec::new();
    py.detach(|| {
        learner::train(&opts, |event| {
            if let learner::RunEvent::Stepped { metrics, .. } = event {
                steps.push(metrics.clone());
            }
        })
    })
    .map_err(value_error)?;
    steps.iter().map(|m| metrics_dict(py, m)).collect()
}
