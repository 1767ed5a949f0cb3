//! `mcaa train`: the whole MCAA loop, one ecological step at a time, with metrics, plots, an
//! atomic checkpoint after every step and the best team as a frozen bundle.

use super::plot::{Series, line_chart};
use anyhow::{Context, Result, bail};
use clap::Args;
use env_sim::scripted::{GreedyTeam, run_episodes};
use env_sim::{EnvBatch, Scenario};
use indicatif::{ProgressBar, ProgressStyle};
use learner::mcaa::VALIDATION_SEED;
use learner::{Mcaa, Metrics, Phase, TrainConfig};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Args, Debug)]
pub struct TrainArgs {
    /// A preset or a scenario TOML file.
    #[arg(long)]
    pub scenario: String,
    /// A training config TOML file (docs/LEARNER.md's hyperparameters); defaults where absent.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Output directory: metrics.csv, metrics.jsonl, *.png, checkpoint.json, team.safetensors.
    #[arg(long)]
    pub out: PathBuf,
    /// Ecological steps to run in total (counting those of a resumed run).
    #[arg(long)]
    pub iterations: Option<usize>,
    /// Wall-clock budget of this invocation: no step starts that would, at the pace of the last
    /// one, end after it.
    #[arg(long)]
    pub minutes: Option<f64>,
    /// Seed of the whole run (default 0).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Continue from DIR/checkpoint.json (scenario, config and seed come from it).
    #[arg(long)]
    pub resume: bool,
    /// A staged scenario's stages switch every N ecological steps (default: its `stage_length`).
    #[arg(long)]
    pub stage_length: Option<u32>,
    /// Threads to train on (default: the available cores). A run's results are the same for
    /// any count; only its speed changes.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Publish `/learner/progress` (mcaa_msgs/TrainingProgress) after every ecological step, on
    /// `ROS_DOMAIN_ID` (localhost unless `ROS_AUTOMATIC_DISCOVERY_RANGE` says otherwise).
    #[arg(long)]
    pub ros: bool,
    /// Write the checkpoint, metrics, plots and bundle after the first step, then after a step
    /// only once this many seconds have passed since the last write (0: after every step), and
    /// always after the last step.
    /// A checkpoint of `loose` is about 40 MB of JSON and the plots are redrawn whole: written
    /// after every step they took as long as a step, out of the run's wall-clock budget. A run
    /// killed between writes resumes from the last one and loses at most this much work.
    #[arg(long, default_value_t = SAVE_EVERY)]
    pub save_every: f64,
}

/// `--save-every`'s default, seconds.
pub const SAVE_EVERY: f64 = 30.0;

/// What `mcaa train` writes, by name.
pub const CHECKPOINT: &str = "checkpoint.json";
pub const BUNDLE: &str = "team.safetensors";

pub fn run(args: TrainArgs) -> Result<()> {
    if args.iterations.is_none() && args.minutes.is_none() {
        bail!("give --iterations N, --minutes M or both: training needs a budget");
    }
    if args.iterations == Some(0) {
        bail!("--iterations must be at least 1");
    }
    if !(args.save_every >= 0.0 && args.save_every.is_finite()) {
        bail!(
            "--save-every must be a number of seconds, 0 or more, not {}",
            args.save_every
        );
    }
    if let Some(m) = args.minutes
        && !(m.is_finite() && m > 0.0)
    {
        bail!("--minutes must be a positive number, not {m}");
    }
    if args.threads == Some(0) {
        bail!("--threads must be at least 1");
    }
    let threads = args
        .threads
        .unwrap_or_else(learner::parallel::available_threads);
    let checkpoint = args.out.join(CHECKPOINT);
    let mut run = if args.resume {
        let run = Mcaa::load_checkpoint(&checkpoint).with_context(
            || "--resume needs the checkpoint of an earlier `mcaa train --out` here",
        )?;
        let asked = Scenario::load(&args.scenario)?;
        if asked.name != run.scenario.name {
            bail!(
                "--resume: the checkpoint trains scenario `{}`, not `{}`",
                run.scenario.name,
                asked.name
            );
        }
        if let Some(seed) = args.seed
            && seed != run.seed
        {
            bail!(
                "--resume: the checkpoint's run has seed {}, not {seed}",
                run.seed
            );
        }
        if let Some(k) = args.stage_length
            && k != run.scenario.stage_length
        {
            bail!(
                "--resume: the checkpoint's stages last {} steps, not {k}",
                run.scenario.stage_length
            );
        }
        if let Some(path) = &args.config {
            let cfg = TrainConfig::load(path)?;
            if cfg != run.cfg {
                bail!(
                    "--resume: {} differs from the checkpoint's config; a run keeps its config",
                    path.display()
                );
            }
        }
        eprintln!(
            "resuming {} at ecological step {} ({:.0} s trained)",
            checkpoint.display(),
            run.iteration,
            run.elapsed
        );
        run
    } else {
        if checkpoint.exists() {
            bail!(
                "{} holds a run already: pass --resume to continue it, or choose another --out",
                checkpoint.display()
            );
        }
        let mut scenario = Scenario::load(&args.scenario)?;
        if let Some(k) = args.stage_length {
            if k == 0 {
                bail!("--stage-length must be at least 1");
            }
            scenario.stage_length = k;
        }
        let cfg = match &args.config {
            Some(path) => TrainConfig::load(path)?,
            None => TrainConfig::default(),
        };
        std::fs::create_dir_all(&args.out)
            .with_context(|| format!("cannot create {}", args.out.display()))?;
        std::fs::write(args.out.join("config.toml"), cfg.to_toml())?;
        Mcaa::new(&scenario, cfg, args.seed.unwrap_or(0), threads)?
    };
    run.threads = threads;
    std::fs::create_dir_all(&args.out)?;

    let target = args.iterations.unwrap_or(usize::MAX);
    let budget = args.minutes.map(|m| m * 60.0);
    let started = Instant::now();
    let bar = match args.iterations {
        Some(n) => ProgressBar::new(n as u64),
        None => ProgressBar::new_spinner(),
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix} [{bar:30}] {pos}/{len} steps, {elapsed} elapsed, eta {eta} | {msg}",
        )
        .unwrap()
        .progress_chars("=> "),
    );
    bar.set_prefix(format!("mcaa train {}", run.scenario.name));
    bar.set_position(run.iteration as u64);
    let progress = if args.ros {
        let ctx = nodes::DdsSettings::from_env()?.context()?;
        Some((nodes::ProgressPublisher::new(&ctx)?, ctx))
    } else {
        None
    };
    let mut last_step = 0.0f64;
    let mut last_save = Instant::now();
    let started_at = run.iteration;
    let mut saved = started_at;
    let mut summary = String::from("no step ran");
    while run.iteration < target {
        let spent = started.elapsed().as_secs_f64();
        if let Some(b) = budget
            && spent + last_step > b
        {
            break;
        }
        let t = Instant::now();
        let step_no = run.iteration + 1;
        let m = run.step(|phase| {
            let what = match phase {
                Phase::Island(s) => format!("island {s}"),
                Phase::Mainland => "mainland".into(),
                Phase::Refine => "refinement".into(),
            };
            bar.set_message(format!("step {step_no}: {what}"));
        })?;
        last_step = t.elapsed().as_secs_f64();
        // The first step's outputs come at once, so that a new run shows itself early.
        let first = saved == started_at;
        if first || last_save.elapsed().as_secs_f64() >= args.save_every || run.iteration >= target
        {
            run.save_checkpoint(&checkpoint)?;
            write_outputs(&run, &args.out)?;
            last_save = Instant::now();
            saved = run.iteration;
        }
        if let Some((p, _)) = &progress {
            p.publish(progress_msg(&m));
        }
        summary = format!(
            "step {}: best {:.1} (held-out {:.1}, {:.0}% visited; export {:.1}), mean {:.1}, mu r/d/c {:.2}/{:.2}/{:.2}, {:.0} s",
            m.iteration,
            m.best_team_fitness,
            m.validation_fitness,
            100.0 * m.validation_visited,
            m.export_fitness,
            m.mean_team_fitness,
            m.mu_rover,
            m.mu_drone,
            m.mu_comms,
            last_step
        );
        bar.set_message(summary.clone());
        bar.inc(1);
        bar.println(&summary);
    }
    bar.finish_and_clear();
    if let Some((p, _)) = &progress {
        p.linger();
    }
    if run.iteration != saved {
        // The budget ended the run between two writes.
        run.save_checkpoint(&checkpoint)?;
        write_outputs(&run, &args.out)?;
    } else if !run.history.is_empty() {
        // Also when no step ran (a resumed run already at its target): the outputs are
        // rewritten from the checkpoint, so a newer `mcaa` redraws an older run's plots.
        write_outputs(&run, &args.out)?;
    }
    let (best, visited) = run
        .best
        .as_ref()
        .map_or((0.0, 0.0), |b| (b.export, b.export_visited));
    println!("{summary}");
    println!(
        "{} ecological steps, {:.0} s trained; exported team on {} fresh held-out episodes: fitness {best:.1}, {:.0}% of POIs visited; wrote {}",
        run.iteration,
        run.elapsed,
        run.cfg.mainland.export_episodes,
        visited * 100.0,
        args.out.display()
    );
    Ok(())
}

/// Metrics, plots and the bundle, rewritten whole from the run's history so that they always agree
/// with the checkpoint (a resumed run never duplicates or loses rows).
fn write_outputs(run: &Mcaa, out: &Path) -> Result<()> {
    let h = &run.history;
    let mut csv = Vec::new();
    for (i, m) in h.iter().enumerate() {
        let cols = csv_columns(m);
        if i == 0 {
            let header: Vec<&str> = cols.iter().map(|(k, _)| k.as_str()).collect();
            writeln!(csv, "{}", header.join(","))?;
        }
        let cells: Vec<&str> = cols.iter().map(|(_, v)| v.as_str()).collect();
        writeln!(csv, "{}", cells.join(","))?;
    }
    write_atomic(&out.join("metrics.csv"), &csv)?;
    let mut jsonl = Vec::new();
    for m in h {
        serde_json::to_writer(&mut jsonl, m)?;
        jsonl.push(b'\n');
    }
    write_atomic(&out.join("metrics.jsonl"), &jsonl)?;
    if let Some(bundle) = run.best_bundle()? {
        bundle.save(&out.join(BUNDLE))?;
    }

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

/// `/learner/progress` of one step's metrics, stamped with the wall clock.
fn progress_msg(m: &Metrics) -> msgs::mcaa_msgs::TrainingProgress {
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    msgs::mcaa_msgs::TrainingProgress {
        header: msgs::std_msgs::Header {
            stamp: msgs::builtin_interfaces::Time {
                sec: now.as_secs().min(i32::MAX as u64) as i32,
                nanosec: now.subsec_nanos(),
            },
            frame_id: String::new(),
        },
        iteration: m.iteration as u32,
        species: vec!["rover".into(), "drone".into(), "comms".into()],
        mu: vec![m.mu_rover as f32, m.mu_drone as f32, m.mu_comms as f32],
        archive_sizes: vec![
            m.archive_rover as u32,
            m.archive_drone as u32,
            m.archive_comms as u32,
        ],
        best_team_fitness: m.best_team_fitness,
        mean_team_fitness: m.mean_team_fitness,
    }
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

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes).with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))
}
