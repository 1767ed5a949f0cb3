//! `mcaa train`: a training run of the library ([`learner::train`]: the MCAA loop, its
//! checkpoints, metrics, plots and bundle), shown with a progress bar, and published on
//! `/learner/progress` when asked.

use anyhow::{Result, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use learner::{Metrics, Phase, RunEvent, RunOptions, Trained};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct TrainArgs {
    /// A preset or a scenario TOML file (with `--resume`, the checkpoint's unless given, and
    /// then checked against it).
    #[arg(long, required_unless_present = "resume")]
    pub scenario: Option<String>,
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

pub use learner::{BUNDLE, CHECKPOINT, SAVE_EVERY};

impl TrainArgs {
    /// The library's options of the run these arguments ask for.
    pub fn options(&self) -> RunOptions {
        RunOptions {
            scenario: self.scenario.clone().unwrap_or_default(),
            config: self.config.clone(),
            out: self.out.clone(),
            iterations: self.iterations,
            minutes: self.minutes,
            seed: self.seed,
            resume: self.resume,
            stage_length: self.stage_length,
            threads: self.threads,
            save_every: self.save_every,
        }
    }
}

pub fn run(args: TrainArgs, ros_args: nodes::RosArgs) -> Result<()> {
    if !args.ros && ros_args != nodes::RosArgs::default() {
        bail!("--ros-args: the learner node runs with --ros only");
    }
    run_options(&args.options(), args.ros.then_some(&ros_args)).map(drop)
}

/// The run `opts` asks for ([`train`]), and the lines that sum it up on stdout.
pub fn run_options(opts: &RunOptions, ros: Option<&nodes::RosArgs>) -> Result<Trained> {
    let done = train(opts, ros)?;
    let (best, visited) = done.export();
    let summary = done
        .last
        .as_ref()
        .map_or_else(|| "no step ran".to_string(), |(m, s)| summary(m, *s));
    println!("{summary}");
    let run = &done.run;
    println!(
        "{} ecological steps, {:.0} s trained; exported team on {} fresh held-out episodes: fitness {best:.1}, {:.0}% of POIs visited; wrote {}",
        run.iteration,
        run.elapsed,
        run.cfg.mainland.export_episodes,
        visited * 100.0,
        opts.out.display()
    );
    Ok(done)
}

/// [`learner::train`] with a progress bar on the terminal, and, with `ros` (the ROS
/// arguments), the learner node `/mcaa_learner` publishing every step's metrics on
/// `/learner/progress`.
pub fn train(opts: &RunOptions, ros: Option<&nodes::RosArgs>) -> Result<Trained> {
    let progress = match ros {
        Some(ros) => {
            let ctx = nodes::DdsSettings::from_env()?.context()?;
            let parameters = nodes::learner_parameters(
                &opts.scenario,
                &opts.out.display().to_string(),
                opts.iterations,
            );
            Some((
                nodes::ProgressPublisher::with_ros(&ctx, ros, parameters)?,
                ctx,
            ))
        }
        None => None,
    };
    let bar = match opts.iterations {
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
    let done = learner::train(opts, |event| match event {
        RunEvent::Resumed {
            checkpoint,
            iteration,
            elapsed,
        } => eprintln!(
            "resuming {} at ecological step {iteration} ({elapsed:.0} s trained)",
            checkpoint.display()
        ),
        RunEvent::Started {
            scenario,
            iteration,
        } => {
            bar.set_prefix(format!("mcaa train {scenario}"));
            bar.set_position(iteration as u64);
        }
        RunEvent::Phase { step, phase } => {
            let what = match phase {
                Phase::Island(s) => format!("island {s}"),
                Phase::Mainland => "mainland".into(),
                Phase::Refine => "refinement".into(),
            };
            bar.set_message(format!("step {step}: {what}"));
        }
        RunEvent::Stepped { metrics, seconds } => {
            if let Some((p, _)) = &progress {
                p.publish(progress_msg(metrics));
            }
            let summary = summary(metrics, seconds);
            bar.set_message(summary.clone());
            bar.inc(1);
            bar.println(&summary);
        }
    });
    bar.finish_and_clear();
    if let Some((p, _)) = &progress {
        p.linger();
    }
    Ok(done?)
}

/// One line on a step.
fn summary(m: &Metrics, seconds: f64) -> String {
    format!(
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
        seconds
    )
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
