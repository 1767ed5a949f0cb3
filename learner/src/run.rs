//! A training run as `mcaa train` makes one, for any caller (the command line, a learner node, a
//! binding): the run started or resumed in a directory, its ecological steps within a budget,
//! and its outputs there, an atomic checkpoint, the metrics as CSV and JSON lines, the plots and
//! the best team as a frozen bundle, written after the first step, then spaced by
//! [`RunOptions::save_every`], and after the last.
//!
//! [`train`] is the one function to call; what a display shows comes through its observer as
//! [`RunEvent`]s.

use crate::error::{Error, Result};
use crate::mcaa::{Mcaa, Metrics, Phase, VALIDATION_SEED};
use crate::plot::{Series, line_chart};
use crate::{TrainConfig, parallel};
use env_sim::scripted::{GreedyTeam, run_episodes};
use env_sim::{EnvBatch, Scenario};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// [`RunOptions::save_every`]'s default, seconds.
pub const SAVE_EVERY: f64 = 30.0;

/// What a run writes, by name, in its directory.
pub const CHECKPOINT: &str = "checkpoint.json";
pub const BUNDLE: &str = "team.safetensors";
pub const CONFIG: &str = "config.toml";
pub const METRICS_CSV: &str = "metrics.csv";
pub const METRICS_JSONL: &str = "metrics.jsonl";

/// How to run: what `mcaa train`'s options say.
#[derive(Clone, Debug, PartialEq)]
pub struct RunOptions {
    /// A preset or a scenario TOML file; with `resume`, empty takes the checkpoint's.
    pub scenario: String,
    /// A training config TOML file; the defaults when absent.
    pub config: Option<PathBuf>,
    /// The run's directory.
    pub out: PathBuf,
    /// Ecological steps to run in total (counting those of a resumed run).
    pub iterations: Option<usize>,
    /// Wall-clock budget of this call: no step starts that would, at the pace of the last one,
    /// end after it.
    pub minutes: Option<f64>,
    /// Seed of the whole run (default 0).
    pub seed: Option<u64>,
    /// Continue from `out`/[`CHECKPOINT`] (scenario, config and seed come from it).
    pub resume: bool,
    /// A staged scenario's stages switch every N ecological steps (default: its own).
    pub stage_length: Option<u32>,
    /// Threads to train on (default: the available cores); results do not depend on it.
    pub threads: Option<usize>,
    /// Outputs after the first step, then only once this many seconds have passed since the
    /// last write (0: after every step), and always after the last step.
    pub save_every: f64,
}

impl RunOptions {
    /// A new run of `scenario` into `out`, every other option at its default (no budget yet).
    pub fn new(scenario: impl Into<String>, out: impl Into<PathBuf>) -> RunOptions {
        RunOptions {
            scenario: scenario.into(),
            config: None,
            out: out.into(),
            iterations: None,
            minutes: None,
            seed: None,
            resume: false,
            stage_length: None,
            threads: None,
            save_every: SAVE_EVERY,
        }
    }

    /// Refuses options no run can have, before any work.
    fn check(&self) -> Result<()> {
        if self.iterations.is_none() && self.minutes.is_none() {
            return Err(Error::NoBudget);
        }
        if self.iterations == Some(0) {
            return Err(Error::ZeroIterations);
        }
        if !(self.save_every >= 0.0 && self.save_every.is_finite()) {
            return Err(Error::SaveEvery(self.save_every));
        }
        if let Some(m) = self.minutes
            && !(m.is_finite() && m > 0.0)
        {
            return Err(Error::Minutes(m));
        }
        if self.threads == Some(0) {
            return Err(Error::ZeroThreads);
        }
        Ok(())
    }
}

/// What a run tells its observer, for progress displays and publishers.
#[derive(Clone, Copy, Debug)]
pub enum RunEvent<'a> {
    /// A run resumed from `checkpoint`, at ecological step `iteration`, `elapsed` seconds trained.
    Resumed {
        checkpoint: &'a Path,
        iteration: usize,
        elapsed: f64,
    },
    /// The steps begin: the run's scenario and the steps it has done.
    Started { scenario: &'a str, iteration: usize },
    /// Step number `step` (1-based) enters a phase.
    Phase { step: usize, phase: Phase },
    /// A step ended, taking `seconds` (its outputs written if they were due).
    Stepped { metrics: &'a Metrics, seconds: f64 },
}

/// A finished call of [`train`]: the run's state, as its checkpoint holds it, and the last step
/// this call ran with its seconds (none when the run was already at its target).
#[derive(Debug)]
pub struct Trained {
    pub run: Mcaa,
    pub last: Option<(Metrics, f64)>,
}

impl Trained {
    /// The exported team's fitness and fraction of POIs visited on the export episodes.
    pub fn export(&self) -> (f64, f64) {
        self.run
            .best
            .as_ref()
            .map_or((0.0, 0.0), |b| (b.export, b.export_visited))
    }
}

/// Starts (or resumes) the run `opts` describes and trains it to its budget, writing its outputs
/// into `opts.out`; `observe` sees its progress.
pub fn train(opts: &RunOptions, mut observe: impl FnMut(RunEvent<'_>)) -> Result<Trained> {
    opts.check()?;
    let threads = opts.threads.unwrap_or_else(parallel::available_threads);
    let checkpoint = opts.out.join(CHECKPOINT);
    let mut run = if opts.resume {
        resume(opts, &checkpoint)?
    } else {
        start(opts, &checkpoint, threads)?
    };
    if opts.resume {
        observe(RunEvent::Resumed {
            checkpoint: &checkpoint,
            iteration: run.iteration,
            elapsed: run.elapsed,
        });
    }
    run.threads = threads;
    create_dir(&opts.out)?;

    let target = opts.iterations.unwrap_or(usize::MAX);
    let budget = opts.minutes.map(|m| m * 60.0);
    let started = Instant::now();
    observe(RunEvent::Started {
        scenario: &run.scenario.name,
        iteration: run.iteration,
    });
    let mut last_step = 0.0f64;
    let mut last_save = Instant::now();
    let started_at = run.iteration;
    let mut saved = started_at;
    let mut last = None;
    while run.iteration < target {
        let spent = started.elapsed().as_secs_f64();
        if let Some(b) = budget
            && spent + last_step > b
        {
            break;
        }
        let t = Instant::now();
        let step = run.iteration + 1;
        let m = run.step(|phase| observe(RunEvent::Phase { step, phase }))?;
        last_step = t.elapsed().as_secs_f64();
        // The first step's outputs come at once, so that a new run shows itself early.
        let first = saved == started_at;
        if first || last_save.elapsed().as_secs_f64() >= opts.save_every || run.iteration >= target
        {
            run.save_checkpoint(&checkpoint)?;
            write_outputs(&run, &opts.out)?;
            last_save = Instant::now();
            saved = run.iteration;
        }
        observe(RunEvent::Stepped {
            metrics: &m,
            seconds: last_step,
        });
        last = Some((m, last_step));
    }
    if run.iteration != saved {
        // The budget ended the run between two writes.
        run.save_checkpoint(&checkpoint)?;
        write_outputs(&run, &opts.out)?;
    } else if !run.history.is_empty() {
        // Also when no step ran (a resumed run already at its target): the outputs are
        // rewritten from the checkpoint, so a newer `mcaa` redraws an older run's plots.
        write_outputs(&run, &opts.out)?;
    }
    Ok(Trained { run, last })
}

/// The run in `checkpoint`, if `opts` agrees with it.
fn resume(opts: &RunOptions, checkpoint: &Path) -> Result<Mcaa> {
    let run = Mcaa::load_checkpoint(checkpoint).map_err(|e| Error::NoCheckpoint {
        source: Box::new(e),
    })?;
    // No scenario asked (empty): the checkpoint's.
    if !opts.scenario.is_empty() {
        let asked = Scenario::load(&opts.scenario)?;
        if asked.name != run.scenario.name {
            return Err(Error::ResumeScenario {
                checkpoint: run.scenario.name.clone(),
                asked: asked.name,
            });
        }
    }
    if let Some(seed) = opts.seed
        && seed != run.seed
    {
        return Err(Error::ResumeSeed {
            checkpoint: run.seed,
            asked: seed,
        });
    }
    if let Some(k) = opts.stage_length
        && k != run.scenario.stage_length
    {
        return Err(Error::ResumeStageLength {
            checkpoint: run.scenario.stage_length,
            asked: k,
        });
    }
    if let Some(path) = &opts.config {
        let cfg = TrainConfig::load(path)?;
        if cfg != run.cfg {
            return Err(Error::ResumeConfig {
                config: path.clone(),
            });
        }
    }
    Ok(run)
}

/// A new run, its directory created and its config written there; refused where a run is.
fn start(opts: &RunOptions, checkpoint: &Path, threads: usize) -> Result<Mcaa> {
    if checkpoint.exists() {
        return Err(Error::RunExists {
            checkpoint: checkpoint.to_path_buf(),
        });
    }
    let mut scenario = Scenario::load(&opts.scenario)?;
    if let Some(k) = opts.stage_length {
        if k == 0 {
            return Err(Error::ZeroStageLength);
        }
        scenario.stage_length = k;
    }
    let cfg = match &opts.config {
        Some(path) => TrainConfig::load(path)?,
        None => TrainConfig::default(),
    };
    create_dir(&opts.out)?;
    let config = opts.out.join(CONFIG);
    std::fs::write(&config, cfg.to_toml()).map_err(|source| Error::Write {
        path: config,
        source,
    })?;
    Mcaa::new(&scenario, cfg, opts.seed.unwrap_or(0), threads)
}

fn create_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|source| Error::CreateDir {
        path: dir.to_path_buf(),
        source,
    })
}

/// Metrics, plots and the bundle, rewritten whole from the run's history so that they always agree
/// with the checkpoint (a resumed run never duplicates or loses rows).
pub fn write_outputs(run: &Mcaa, out: &Path) -> Result<()> {
    let h = &run.history;
    let mut csv = Vec::new();
    for (i, m) in h.iter().enumerate() {
        let cols = csv_columns(m);
        if i == 0 {
            let header: Vec<&str> = cols.iter().map(|(k, _)| k.as_str()).collect();
            csv.extend_from_slice(header.join(",").as_bytes());
            csv.push(b'\n');
        }
        let cells: Vec<&str> = cols.iter().map(|(_, v)| v.as_str()).collect();
        csv.extend_from_slice(cells.join(",").as_bytes());
        csv.push(b'\n');
    }
    write_atomic(&out.join(METRICS_CSV), &csv)?;
    let mut jsonl = Vec::new();
    for m in h {
        serde_json::to_writer(&mut jsonl, m).expect("metrics serialise");
        jsonl.push(b'\n');
    }
    write_atomic(&out.join(METRICS_JSONL), &jsonl)?;
    if let Some(bundle) = run.best_bundle()? {
        let path = out.join(BUNDLE);
        bundle
            .save(&path)
            .map_err(|source| Error::Write { path, source })?;
    }
    write_plots(run, out)
}

/// `fitness.png`, `visited.png`, `mu.png` and `archive.png` of the run's history.
fn write_plots(run: &Mcaa, out: &Path) -> Result<()> {
    let h = &run.history;
    let xs = |f: fn(&Metrics) -> f64| -> Vec<(f64, f64)> {
        h.iter().map(|m| (m.iteration as f64, f(m))).collect()
    };
    // mu starts uniform (w = 0) before the first step.
    let mu_from_start = |f: fn(&Metrics) -> f64| -> Vec<(f64, f64)> {
        std::iter::once((0.0, 1.0 / 3.0)).chain(xs(f)).collect()
    };
    let name = &run.scenario.name;
    // The bar to beat: the scripted greedy team (the scenario's default team) on the same
    // held-out seeds as the exported team, per stage.
    let mut greedy: Vec<(usize, (f64, f64))> = Vec::new();
    for m in h {
        if !greedy.iter().any(|(s, _)| *s == m.stage) {
            greedy.push((m.stage, greedy_reference(run, m.stage - 1)?));
        }
    }
    let reference = |pick: fn(&(f64, f64)) -> f64| -> Vec<(f64, f64)> {
        h.iter()
            .map(|m| {
                let g = &greedy.iter().find(|(s, _)| *s == m.stage).unwrap().1;
                (m.iteration as f64, pick(g))
            })
            .collect()
    };
    line_chart(
        &out.join("fitness.png"),
        &format!("MCAA on {name}: team fitness (eq. 9)"),
        "ecological step",
        "team fitness",
        &[
            Series::new("best team (mainland)", xs(|m| m.best_team_fitness)),
            Series::new("mean team", xs(|m| m.mean_team_fitness)),
            Series::new("best team on held-out seeds", xs(|m| m.validation_fitness)),
            Series::new("exported team on export seeds", xs(|m| m.export_fitness)),
            Series::new("scripted greedy team, held-out seeds", reference(|g| g.0)),
        ],
    )?;
    line_chart(
        &out.join("visited.png"),
        &format!("MCAA on {name}: POIs visited by the best team"),
        "ecological step",
        "fraction of POIs visited",
        &[
            Series::new("best team (mainland)", xs(|m| m.pois_visited)),
            Series::new("best team on held-out seeds", xs(|m| m.validation_visited)),
            Series::new("scripted greedy team, same seeds", reference(|g| g.1)),
        ],
    )?;
    line_chart(
        &out.join("mu.png"),
        &if run.scenario.is_staged() {
            format!(
                "MCAA on {name}: mu (eq. 3), stage switch every {} steps",
                run.scenario.stage_length
            )
        } else {
            format!("MCAA on {name}: team composition mu (eq. 3)")
        },
        "ecological step",
        "mu",
        &[
            Series::new("rover", mu_from_start(|m| m.mu_rover)),
            Series::new("drone", mu_from_start(|m| m.mu_drone)),
            Series::new("comms", mu_from_start(|m| m.mu_comms)),
        ],
    )?;
    line_chart(
        &out.join("archive.png"),
        &format!("MCAA on {name}: island archives"),
        "ecological step",
        "policies / occupied cells",
        &[
            Series::new("rover archive", xs(|m| m.archive_rover as f64)),
            Series::new("drone archive", xs(|m| m.archive_drone as f64)),
            Series::new("rover coverage", xs(|m| m.coverage_rover as f64)),
            Series::new("drone coverage", xs(|m| m.coverage_drone as f64)),
        ],
    )?;
    Ok(())
}

/// Mean team fitness and fraction visited of the scripted greedy team on the validation seeds.
fn greedy_reference(run: &Mcaa, stage: usize) -> Result<(f64, f64)> {
    let scenario = run.scenario.stage(stage)?;
    let n = run.cfg.mainland.validation_episodes;
    let mut batch = EnvBatch::uniform(&scenario, scenario.team, n)?;
    let seeds: Vec<u64> = (0..n as u64).map(|i| VALIDATION_SEED + i).collect();
    run_episodes(&mut batch, &mut GreedyTeam::new(&scenario), &seeds, |_| {})?;
    let (mut f, mut v) = (0.0, 0.0);
    for e in 0..n {
        let s = batch.episode_score(e);
        f += s.team_fitness / n as f64;
        v += s.fraction_visited() / n as f64;
    }
    Ok((f, v))
}

/// The columns of `metrics.csv`: the fields of [`Metrics`] in declaration order, so that the
/// CSV, the JSON lines and the type cannot disagree.
fn csv_columns(m: &Metrics) -> Vec<(String, String)> {
    let serde_json::Value::Object(map) = serde_json::to_value(m).expect("metrics serialise") else {
        unreachable!("metrics are a struct")
    };
    map.into_iter()
        .map(|(k, v)| {
            let cell = match v {
                serde_json::Value::Number(n) => n.to_string(),
                other => other.to_string(),
            };
            (k, cell)
        })
        .collect()
}

/// `bytes` to `path` by a temporary file renamed over it.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes).map_err(|source| Error::Write {
        path: tmp.clone(),
        source,
    })?;
    std::fs::rename(&tmp, path).map_err(|source| Error::Write {
        path: path.to_path_buf(),
        source,
    })
}
