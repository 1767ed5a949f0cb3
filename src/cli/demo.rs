//! `mcaa demo`: the whole mission in one command, for a newcomer. It trains a team with MCAA on
//! `loose`, exports it, deploys it as ROS 2 nodes on this machine (DDS on loopback), records the
//! deployed episode to a bag, checks the bag's scores, draws the episode, and compares the learned
//! team with the scripted `greedy-basic`, `greedy` and `oracle` teams on the same unseen seeds.

use super::launch::{AgentsMode, LaunchArgs, RunArgs};
use super::simulate::{PolicyKind, Report, SimulateArgs};
use anyhow::{Context, Result, bail};
use clap::Args;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Training budget in minutes.
    #[arg(long, default_value_t = 5.0)]
    pub minutes: f64,
    /// Where everything goes (created; it must not exist, or be empty).
    #[arg(long, default_value = "runs/demo")]
    pub out: PathBuf,
    /// Seed of the training run.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Unseen episodes the learned team and the scripted ones are compared on.
    #[arg(long, default_value_t = 100)]
    pub episodes: u64,
    /// How the deployed team runs: one process per agent, or one process hosting every slot.
    #[arg(long, value_enum, default_value_t = AgentsMode::Process)]
    pub agents: AgentsMode,
}

/// Seeds nothing in training uses (training, validation and export seeds are elsewhere).
const UNSEEN_SEED: u64 = 5_000_000;
const SCENARIO: &str = "loose";

fn heading(k: usize, what: &str) {
    eprintln!("\n[{k}/5] {what}");
}

fn simulate(policy: PolicyKind, bundle: Option<&Path>, episodes: u64) -> Result<Report> {
    let args = SimulateArgs {
        scenario: SCENARIO.into(),
        episodes,
        seed: Some(UNSEEN_SEED),
        policy,
        bundle: bundle.map(Path::to_path_buf),
        stage: 1,
        json: false,
        dump: None,
        record: None,
        batch: 64,
        species: Vec::new(),
    };
    Ok(super::simulate::play(&args)?.0)
}

pub fn run(args: DemoArgs) -> Result<()> {
    if !(args.minutes.is_finite() && args.minutes > 0.0) {
        bail!("--minutes must be a positive number, not {}", args.minutes);
    }
    if args.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    if args.out.exists()
        && std::fs::read_dir(&args.out)
            .with_context(|| format!("cannot read {}", args.out.display()))?
            .next()
            .is_some()
    {
        bail!(
            "{} is not empty: a demo writes a fresh directory (remove it, or give --out)",
            args.out.display()
        );
    }
    let started = Instant::now();
    let train_dir = args.out.join("train");
    let bundle = train_dir.join(super::train::BUNDLE);
    let bag = args.out.join("episode");
    let (png, gif) = (args.out.join("episode.png"), args.out.join("episode.gif"));

    heading(
        1,
        &format!(
            "training a team with MCAA on {SCENARIO} for {} minutes, on {} threads",
            args.minutes,
            learner::available_threads()
        ),
    );
    let mut run = learner::RunOptions::new(SCENARIO, &train_dir);
    (run.minutes, run.seed) = (Some(args.minutes), Some(args.seed));
    super::train::run_options(&run, None)?;

    let domain = std::env::var("ROS_DOMAIN_ID").unwrap_or_else(|_| "0".into());
    heading(
        2,
        &format!(
            "deploying the trained team as ROS 2 nodes (DDS domain {domain}, this machine only), \
             recording the episode to {}",
            bag.display()
        ),
    );
    let deployed = super::launch::play(&LaunchArgs {
        agents: args.agents,
        external: Vec::new(),
        run: RunArgs {
            scenario: SCENARIO.into(),
            bundle: bundle.clone(),
            episodes: 1,
            seed: Some(UNSEEN_SEED),
            stage: 1,
            json: false,
            dump: None,
            record: Some(bag.clone()),
            step_timeout: 2.0,
            start_timeout: 60.0,
            max_missed: 3,
            rate: None,
            watchers: 0,
            clock: super::launch::ClockStart::Zero,
        },
    })?;
    eprintln!(
        "deployed episode (seed {UNSEEN_SEED}): team fitness {:.1}, {:.0}% of POIs visited",
        deployed.team_fitness.mean,
        100.0 * deployed.fraction_visited.mean
    );

    // From the deployment on, Ctrl-C (SIGINT, SIGTERM) is caught: stop between the steps.
    let stop = nodes::stop_on_signals();
    let interrupted = || -> Result<()> {
        if stop.load(std::sync::atomic::Ordering::Relaxed) {
            bail!("interrupted");
        }
        Ok(())
    };
    interrupted()?;
    heading(
        3,
        "checking the bag's scores and drawing the deployed episode",
    );
    let recorded = bags::Bag::open(&bag)?;
    let scenario = bags::eval::scenario_of(&recorded, None)?;
    let check = bags::eval::eval(&recorded, &scenario)?;
    if !check.ok() {
        bail!(
            "the recorded scores disagree with the recomputed ones: see `mcaa bag eval {}`",
            bag.display()
        );
    }
    super::bag::render_to(&recorded, &scenario, &png, None, 120)?;
    interrupted()?;
    super::bag::render_to(&recorded, &scenario, &gif, None, 120)?;
    interrupted()?;

    heading(
        4,
        &format!(
            "comparing the learned team with the scripted teams on {} unseen episodes",
            args.episodes
        ),
    );
    let bar = indicatif::ProgressBar::new(4).with_style(
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} teams {msg}").unwrap(),
    );
    let mut rows = Vec::new();
    for (name, kind, b) in [
        ("MCAA (learned)", PolicyKind::Bundle, Some(bundle.as_path())),
        ("greedy-basic (scripted)", PolicyKind::GreedyBasic, None),
        ("greedy (scripted)", PolicyKind::Greedy, None),
        ("oracle (sees everything)", PolicyKind::Oracle, None),
    ] {
        bar.set_message(name);
        rows.push((name, simulate(kind, b, args.episodes)?));
        bar.inc(1);
        interrupted()?;
    }
    bar.finish_and_clear();

    heading(5, "summary");
    let oracle = rows[3].1.team_fitness.mean;
    println!(
        "\nmcaa demo: {SCENARIO}, {} unseen episodes (seeds {UNSEEN_SEED}..), {:.1} minutes of training",
        args.episodes, args.minutes
    );
    println!(
        "| team | team fitness | fraction of oracle | POIs visited | rovers / drones / comms |"
    );
    println!("|---|---|---|---|---|");
    for (name, r) in &rows {
        println!(
            "| {name} | {:.1} ± {:.1} | {:.2} | {:.2} | {}/{}/{} |",
            r.team_fitness.mean,
            r.team_fitness.std,
            r.team_fitness.mean / oracle,
            r.fraction_visited.mean,
            r.team.rovers,
            r.team.drones,
            r.team.comms
        );
    }
    let secs = started.elapsed().as_secs_f64();
    println!(
        "\ndeployed over ROS 2 ({}): team fitness {:.1} on seed {UNSEEN_SEED}, the bag re-scored \
         to the same figure",
        args.agents.describe(),
        deployed.team_fitness.mean
    );
    println!(
        "done in {:.0} s on {} cores; wrote:",
        secs,
        learner::available_threads()
    );
    for (what, p) in [
        ("team bundle", bundle),
        ("training plots", train_dir.join("fitness.png")),
        ("", train_dir.join("visited.png")),
        ("", train_dir.join("mu.png")),
        ("metrics", train_dir.join("metrics.csv")),
        ("episode bag", bag),
        ("picture", png),
        ("animation", gif),
    ] {
        println!("  {what:15} {}", p.display());
    }
    Ok(())
}
