//! `mcaa experiment`: the paper's experiments (section 5), measured. Every method trains on N seeds
//! within the same budget, through `mcaa train` itself; each exported team is scored on unseen
//! episodes beside the scripted teams; the curves, figures and a summary table are written.
//!
//! A run already finished is kept, one cut short is resumed from its checkpoint: an experiment
//! killed halfway picks up where it stopped when the same command runs again.

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use learner::{Mcaa, Metrics, RunOptions, TrainConfig};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::plot::{Band, Series, band_chart, line_chart};
use super::simulate::{PolicyKind, SimulateArgs};
use super::train::{BUNDLE, CHECKPOINT};

#[derive(Args)]
pub struct ExperimentArgs {
    /// loose (fig. 3), tight (tight-3 and tight-5, fig. 4) or adapt (the composition through
    /// the stages, fig. 5).
    #[arg(value_enum)]
    pub experiment: Experiment,
    /// Training seeds per method (0..N).
    #[arg(long, default_value_t = 3)]
    pub seeds: u64,
    /// Wall-clock budget of each training run, in minutes.
    #[arg(long)]
    pub minutes: Option<f64>,
    /// Ecological steps of each training run (with --minutes, whichever comes first; adapt's
    /// default is three stages).
    #[arg(long)]
    pub iterations: Option<usize>,
    /// Where the runs, curves, figures and summary go.
    #[arg(long)]
    pub out: PathBuf,
    /// Methods to run, comma separated.
    #[arg(long, value_enum, value_delimiter = ',', default_values_t = ALL_METHODS)]
    pub methods: Vec<Method>,
    /// A training config whose sizes every method uses (each method sets its own options on
    /// top); the shipped defaults otherwise.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Unseen episodes each exported team and each scripted team is scored on.
    #[arg(long, default_value_t = 100)]
    pub episodes: u64,
    /// First seed of those episodes (no training run uses them).
    #[arg(long, default_value_t = 5_000_000)]
    pub eval_seed: u64,
    /// Ecological steps per stage of `adapt`.
    #[arg(long)]
    pub stage_length: Option<u32>,
    /// Threads of each run (default: the available cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Observations without the own position (`observe_position = false`, the paper's
    /// vectors) for every method and scripted team: the scenarios are written to
    /// `OUT/configs/<scenario>.scenario.toml` and trained from there.
    #[arg(long)]
    pub no_position: bool,
    /// Only this shard's runs, I of N (0 <= I < N): the runs, in the order the experiment lists
    /// them, dealt out in turn, run k to shard k mod N. For job arrays (Slurm, Kubernetes) on
    /// one shared `--out`; then `--merge` writes the tables and figures. merl-mu needs every
    /// mcaa run finished first (it trains on the composition they learnt).
    #[arg(long, value_parser = parse_shard, conflicts_with = "merge")]
    pub shard: Option<(usize, usize)>,
    /// Trains nothing: gathers the finished runs of every shard in `--out` and writes the
    /// tables, curves and figures the unsharded command writes. Refuses, naming them, runs
    /// that have not finished.
    #[arg(long)]
    pub merge: bool,
}

fn parse_shard(text: &str) -> Result<(usize, usize), String> {
    let bad = || format!("`{text}` is not I/N with 0 <= I < N (0/3, 1/3, 2/3)");
    let (i, n) = text.split_once('/').ok_or_else(bad)?;
    let (i, n): (usize, usize) = (
        i.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if n == 0 || i >= n {
        return Err(bad());
    }
    Ok((i, n))
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum Experiment {
    Loose,
    Tight,
    Adapt,
}

impl Experiment {
    fn scenarios(self) -> &'static [&'static str] {
        match self {
            Experiment::Loose => &["loose"],
            Experiment::Tight => &["tight-3", "tight-5"],
            Experiment::Adapt => &["adapt"],
        }
    }
}

/// A learner compared in the experiments.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// MCAA with the shipped defaults.
    Mcaa,
    /// MCAA with its islands started from clones of the `greedy` script (`islands.start =
    /// "greedy"`, behaviour cloning): beyond the paper, and not among the default methods.
    McaaGreedyStart,
    /// MCAA as the paper states it: every option beyond it at the paper's value.
    Paper,
    /// MERL: evolution on the team fitness plus a PPO learner on the dense reward migrating
    /// into it; every team of the uniform composition.
    Merl,
    /// MERL with every team of the composition MCAA learnt (the mean final mu of this
    /// experiment's `mcaa` runs, which must come first).
    MerlMu,
    /// Malthusian RL: PPO learners on the team-derived reward, mu re-allocated by a softmax of
    /// each species' mean return, no evolution.
    Malthusian,
    /// PPO with the intrinsic curiosity module, one learner per species, uniform composition.
    Icm,
}

impl Method {
    fn name(self) -> &'static str {
        match self {
            Method::Mcaa => "mcaa",
            Method::McaaGreedyStart => "mcaa-greedy-start",
            Method::Paper => "paper",
            Method::Merl => "merl",
            Method::MerlMu => "merl-mu",
            Method::Malthusian => "malthusian",
            Method::Icm => "icm",
        }
    }

    /// The method's config at the sizes of `base`; `learnt_mu` is what MCAA learnt here.
    fn config(self, base: &TrainConfig, learnt_mu: Option<[f64; 3]>) -> TrainConfig {
        let base = base.clone();
        match self {
            Method::Mcaa => base,
            Method::McaaGreedyStart => {
                let mut cfg = base;
                cfg.islands.start = learner::config::IslandStart::Greedy;
                cfg
            }
            Method::Paper => base.with_paper_options(),
            Method::Merl => {
                let mut cfg = base.with_merl();
                cfg.balance.initial_mu = None;
                cfg
            }
            Method::MerlMu => {
                let mut cfg = base.with_merl();
                cfg.balance.initial_mu = learnt_mu;
                cfg
            }
            Method::Malthusian => base.with_malthusian(),
            Method::Icm => base.with_icm(),
        }
    }
}

/// The methods run when `--methods` is not given, MCAA first (MERL with MCAA's composition
/// needs its runs).
const ALL_METHODS: [Method; 6] = [
    Method::Mcaa,
    Method::Paper,
    Method::Merl,
    Method::MerlMu,
    Method::Malthusian,
    Method::Icm,
];

/// The order methods run and report in: the defaults', with the greedy start after MCAA.
const ORDER: [Method; 7] = [
    Method::Mcaa,
    Method::McaaGreedyStart,
    Method::Paper,
    Method::Merl,
    Method::MerlMu,
    Method::Malthusian,
    Method::Icm,
];

/// What a finished run scored on the unseen episodes: `eval.json` in its directory.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Scored {
    method: Method,
    seed: u64,
    scenario: String,
    stage: usize,
    team_fitness: f64,
    team_fitness_std: f64,
    visited: f64,
    team: [usize; 3],
    steps: usize,
    seconds: f64,
    /// The unseen episodes it was scored on (`--eval-seed`, `--episodes`): a score on other
    /// episodes is not reused (absent in files of earlier versions: re-scored).
    #[serde(default)]
    eval_seed: Option<u64>,
    #[serde(default)]
    episodes: Option<u64>,
}

const SCRIPTED: [(&str, PolicyKind); 4] = [
    ("random", PolicyKind::Random),
    ("greedy-basic", PolicyKind::GreedyBasic),
    ("greedy", PolicyKind::Greedy),
    ("oracle", PolicyKind::Oracle),
];

pub fn run(args: ExperimentArgs) -> Result<()> {
    if args.seeds == 0 {
        bail!("--seeds must be at least 1");
    }
    if args.methods.is_empty() {
        bail!("--methods names no method");
    }
    let adapt = args.experiment == Experiment::Adapt;
    let stage_length = args.stage_length.unwrap_or(30);
    let iterations = match (args.iterations, adapt) {
        (Some(n), _) => Some(n),
        (None, true) => Some(3 * stage_length as usize),
        (None, false) => None,
    };
    if iterations.is_none() && args.minutes.is_none() {
        bail!("give --minutes M, --iterations N or both: each run needs a budget");
    }
    let base = match &args.config {
        Some(path) => TrainConfig::load(path)?,
        None => TrainConfig::default(),
    };
    // MCAA first: MERL with MCAA's composition is configured from its runs.
    let mut methods = args.methods.clone();
    methods.sort_by_key(|m| ORDER.iter().position(|x| x == m));
    methods.dedup();
    if methods.contains(&Method::MerlMu) && !methods.contains(&Method::Mcaa) {
        bail!("--methods: merl-mu runs with the composition mcaa learns; add mcaa");
    }
    std::fs::create_dir_all(args.out.join("configs"))
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let total = args.experiment.scenarios().len() * methods.len() * args.seeds as usize;
    // Runs are numbered 1..=total in the order below, which `--shard` deals out.
    let mut k = 0;
    let mut missing: Vec<String> = Vec::new();
    let mut summary = String::new();
    writeln!(
        summary,
        "# mcaa experiment {:?}{}\n\n{} seeds per method, each run {}; every team scored on {} \
         unseen episodes (seeds {}..).\n",
        args.experiment,
        if args.no_position {
            ", observations without the own position"
        } else {
            ""
        },
        args.seeds,
        budget_text(args.minutes, iterations),
        args.episodes,
        args.eval_seed
    )?;
    for &name in args.experiment.scenarios() {
        let dir = args.out.join(name);
        let scenario_file = scenario_source(&args, name)?;
        let scenario = scenario_file.as_str();
        let mut scored: Vec<Scored> = Vec::new();
        let mut histories: Vec<(Method, u64, Vec<Metrics>)> = Vec::new();
        for method in &methods {
            let runs: Vec<(usize, u64)> = (0..args.seeds)
                .map(|seed| (k + 1 + seed as usize, seed))
                .collect();
            k += runs.len();
            let mine: Vec<(usize, u64)> = runs
                .iter()
                .copied()
                .filter(|&(j, _)| args.shard.is_none_or(|(i, n)| (j - 1) % n == i))
                .collect();
            if mine.is_empty() {
                continue;
            }
            // merl-mu trains on the composition the mcaa runs learnt: in a shard, every one of
            // them, finished by whichever shard ran it.
            let learnt_mu = if *method == Method::MerlMu && args.shard.is_some() {
                let mut mcaa_runs = Vec::new();
                for seed in 0..args.seeds {
                    let run_dir = dir.join(format!("{}-s{seed}", Method::Mcaa.name()));
                    if finished(&args, &run_dir).is_none() {
                        bail!(
                            "merl-mu trains on the composition the mcaa runs learn, and {} has not \
                             finished: run every shard with --methods mcaa first",
                            run_dir.display()
                        );
                    }
                    let history = Mcaa::load_checkpoint(&run_dir.join(CHECKPOINT))?.history;
                    mcaa_runs.push((Method::Mcaa, seed, history));
                }
                learnt_mu(&mcaa_runs)
            } else {
                learnt_mu(&histories)
            };
            let config = args
                .out
                .join("configs")
                .join(format!("{name}-{}.toml", method.name()));
            std::fs::write(&config, method.config(&base, learnt_mu).to_toml())?;
            let config = &config;
            for (j, seed) in mine {
                let run_dir = dir.join(format!("{}-s{seed}", method.name()));
                let s = if args.merge {
                    match finished(&args, &run_dir) {
                        Some(s) => s,
                        None => {
                            missing.push(run_dir.display().to_string());
                            continue;
                        }
                    }
                } else {
                    eprintln!(
                        "[{j}/{total}] {name}: {} seed {seed} -> {}",
                        method.name(),
                        run_dir.display()
                    );
                    train_and_score(&args, scenario, *method, config, seed, &run_dir, iterations)?
                };
                let history = Mcaa::load_checkpoint(&run_dir.join(CHECKPOINT))?.history;
                histories.push((*method, seed, history));
                scored.push(s);
            }
        }
        if args.shard.is_some() {
            continue;
        }
        if !missing.is_empty() {
            bail!(
                "--merge: {} of the runs have not finished: {}",
                missing.len(),
                missing.join(", ")
            );
        }
        let stage = if adapt { 3 } else { 1 };
        let mut levels = Vec::new();
        for (name, kind) in SCRIPTED {
            let r = score(&args, scenario, stage, kind, None)?;
            levels.push((name, r.0, r.1, r.2));
        }
        write_scenario(&dir, name, &methods, &scored, &histories, &levels, adapt)?;
        summary.push_str(&table(name, stage, &scored, &levels, &methods));
    }
    if let Some((i, n)) = args.shard {
        println!(
            "shard {i}/{n} done; when every shard is, `mcaa experiment ... --merge` (the same \
             arguments) writes the tables and figures"
        );
        return Ok(());
    }
    let path = args.out.join("summary.md");
    std::fs::write(&path, &summary)?;
    println!("{summary}");
    println!("wrote {}", args.out.display());
    Ok(())
}

/// What the runs and the scoring load for preset `name`: the preset itself, or with
/// `--no-position` a scenario file of it without the own position.
fn scenario_source(args: &ExperimentArgs, name: &str) -> Result<String> {
    if !args.no_position {
        return Ok(name.into());
    }
    let mut scenario = env_sim::Scenario::load(name)?;
    scenario.observe_position = false;
    let path = args
        .out
        .join("configs")
        .join(format!("{name}.scenario.toml"));
    std::fs::write(&path, scenario.to_toml())
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(path.to_string_lossy().into_owned())
}

fn budget_text(minutes: Option<f64>, iterations: Option<usize>) -> String {
    match (minutes, iterations) {
        (Some(m), Some(n)) => format!("{m} minutes or {n} ecological steps, whichever first"),
        (Some(m), None) => format!("{m} minutes"),
        (None, Some(n)) => format!("{n} ecological steps"),
        (None, None) => unreachable!("checked"),
    }
}

/// The score of a run in `dir` that finished and was scored on this experiment's unseen
/// episodes, if it did.
fn finished(args: &ExperimentArgs, dir: &Path) -> Option<Scored> {
    let text = std::fs::read_to_string(dir.join("eval.json")).ok()?;
    let s: Scored = serde_json::from_str(&text).ok()?;
    (s.eval_seed == Some(args.eval_seed) && s.episodes == Some(args.episodes)).then_some(s)
}

/// Trains (or resumes, or keeps) one run, then scores its exported team.
fn train_and_score(
    args: &ExperimentArgs,
    scenario: &str,
    method: Method,
    config: &Path,
    seed: u64,
    dir: &Path,
    iterations: Option<usize>,
) -> Result<Scored> {
    let eval = dir.join("eval.json");
    if let Some(s) = finished(args, dir) {
        eprintln!("  finished before: {:.1}", s.team_fitness);
        return Ok(s);
    }
    if eval.exists() {
        // The summary's rows must all be scored on the same unseen episodes.
        eprintln!("  scored on other episodes before: scored again");
    }
    let resume = dir.join(CHECKPOINT).exists();
    // The budget is the run's in all: a resumed run gets what its earlier sessions left.
    let mut minutes = args.minutes;
    let mut done = false;
    if resume {
        let run = Mcaa::load_checkpoint(&dir.join(CHECKPOINT))?;
        if let Some(m) = minutes {
            let left = m - run.elapsed / 60.0;
            done |= left <= 0.0;
            minutes = Some(left.max(1e-6));
        }
        done |= iterations.is_some_and(|n| run.iteration >= n);
    }
    if !done {
        train(
            args, scenario, config, seed, dir, iterations, minutes, resume,
        )?;
    }
    let run = Mcaa::load_checkpoint(&dir.join(CHECKPOINT))?;
    let stage = run.stage_index() + 1;
    let bundle = dir.join(BUNDLE);
    if !bundle.exists() {
        bail!("{}: the run exported no team", dir.display());
    }
    let (fitness, sd, visited, team) =
        score(args, scenario, stage, PolicyKind::Bundle, Some(&bundle))?;
    let s = Scored {
        method,
        seed,
        scenario: scenario.into(),
        stage,
        team_fitness: fitness,
        team_fitness_std: sd,
        visited,
        team,
        steps: run.iteration,
        seconds: run.elapsed,
        eval_seed: Some(args.eval_seed),
        episodes: Some(args.episodes),
    };
    std::fs::write(&eval, serde_json::to_string_pretty(&s)?)?;
    Ok(s)
}

#[allow(clippy::too_many_arguments)]
fn train(
    args: &ExperimentArgs,
    scenario: &str,
    config: &Path,
    seed: u64,
    dir: &Path,
    iterations: Option<usize>,
    minutes: Option<f64>,
    resume: bool,
) -> Result<()> {
    let opts = RunOptions {
        config: Some(config.to_path_buf()),
        iterations,
        minutes,
        seed: Some(seed),
        resume,
        stage_length: (args.experiment == Experiment::Adapt)
            .then_some(args.stage_length.unwrap_or(30)),
        threads: args.threads,
        ..RunOptions::new(scenario, dir)
    };
    super::train::run_options(&opts, None).map(drop)
}

/// Team fitness (mean, sd), POIs visited and team of a team on the unseen episodes.
fn score(
    args: &ExperimentArgs,
    scenario: &str,
    stage: usize,
    policy: PolicyKind,
    bundle: Option<&Path>,
) -> Result<(f64, f64, f64, [usize; 3])> {
    let sim = SimulateArgs {
        scenario: scenario.into(),
        episodes: args.episodes,
        seed: Some(args.eval_seed),
        policy,
        bundle: bundle.map(Path::to_path_buf),
        stage,
        json: false,
        dump: None,
        record: None,
        batch: 64,
        species: Vec::new(),
    };
    let r = super::simulate::play(&sim)?.0;
    Ok((
        r.team_fitness.mean,
        r.team_fitness.std,
        r.fraction_visited.mean,
        [r.team.rovers, r.team.drones, r.team.comms],
    ))
}

/// The mean over the finished `mcaa` runs of their last mu.
fn learnt_mu(histories: &[(Method, u64, Vec<Metrics>)]) -> Option<[f64; 3]> {
    let last: Vec<&Metrics> = histories
        .iter()
        .filter(|(m, _, _)| *m == Method::Mcaa)
        .filter_map(|(_, _, h)| h.last())
        .collect();
    if last.is_empty() {
        return None;
    }
    let n = last.len() as f64;
    Some([
        last.iter().map(|m| m.mu_rover).sum::<f64>() / n,
        last.iter().map(|m| m.mu_drone).sum::<f64>() / n,
        last.iter().map(|m| m.mu_comms).sum::<f64>() / n,
    ])
}

/// The value of a run's curve at wall time `t`: the last step finished by then.
fn at_time(h: &[Metrics], t: f64, f: fn(&Metrics) -> f64) -> Option<f64> {
    h.iter().take_while(|m| m.seconds <= t).last().map(f)
}

/// Mean, worst and best over runs on a shared x grid; x where a run has no point yet is left
/// out for all (so the band never mixes runs in and out).
fn band(
    runs: &[&Vec<Metrics>],
    xs: &[f64],
    at: impl Fn(&[Metrics], f64) -> Option<f64>,
) -> Vec<(f64, f64, f64, f64)> {
    xs.iter()
        .filter_map(|&x| {
            let v: Option<Vec<f64>> = runs.iter().map(|h| at(h, x)).collect();
            let v = v?;
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            Some((x, mean, lo, hi))
        })
        .collect()
}

fn write_scenario(
    dir: &Path,
    scenario: &str,
    methods: &[Method],
    scored: &[Scored],
    histories: &[(Method, u64, Vec<Metrics>)],
    levels: &[(&str, f64, f64, f64)],
    adapt: bool,
) -> Result<()> {
    // Every curve of every run, one row per ecological step.
    let mut csv = String::from(
        "method,seed,iteration,stage,seconds,validation_fitness,validation_visited,export_fitness,best_team_fitness,mean_team_fitness,mu_rover,mu_drone,mu_comms\n",
    );
    for (method, seed, h) in histories {
        for m in h {
            writeln!(
                csv,
                "{},{},{},{},{:.3},{:.4},{:.4},{:.4},{:.4},{:.4},{:.5},{:.5},{:.5}",
                method.name(),
                seed,
                m.iteration,
                m.stage,
                m.seconds,
                m.validation_fitness,
                m.validation_visited,
                m.export_fitness,
                m.best_team_fitness,
                m.mean_team_fitness,
                m.mu_rover,
                m.mu_drone,
                m.mu_comms
            )?;
        }
    }
    std::fs::write(dir.join("curves.csv"), csv)?;
    let mut held = String::from(
        "method,seed,stage,team_fitness,team_fitness_std,visited,rovers,drones,comms,steps,seconds\n",
    );
    for s in scored {
        writeln!(
            held,
            "{},{},{},{:.3},{:.3},{:.4},{},{},{},{},{:.1}",
            s.method.name(),
            s.seed,
            s.stage,
            s.team_fitness,
            s.team_fitness_std,
            s.visited,
            s.team[0],
            s.team[1],
            s.team[2],
            s.steps,
            s.seconds
        )?;
    }
    for (name, f, sd, v) in levels {
        writeln!(held, "{name},,,{f:.3},{sd:.3},{v:.4},,,,,")?;
    }
    std::fs::write(dir.join("heldout.csv"), held)?;

    // The figures: each step's best team re-scored on the run's fixed held-out episodes, mean
    // and band over seeds, against wall time and ecological steps; the scripted teams as lines
    // (on the experiment's unseen episodes).
    let lines: Vec<(&str, f64)> = levels
        .iter()
        .filter(|l| l.0 != "random")
        .map(|l| (l.0, l.1))
        .collect();
    let runs_of = |m: Method| -> Vec<&Vec<Metrics>> {
        histories
            .iter()
            .filter(|(k, _, _)| *k == m)
            .map(|(_, _, h)| h)
            .collect()
    };
    let max_t = histories
        .iter()
        .filter_map(|(_, _, h)| h.last().map(|m| m.seconds))
        .fold(0.0, f64::max);
    let grid: Vec<f64> = (1..=60).map(|i| max_t * i as f64 / 60.0).collect();
    let max_steps = histories.iter().map(|(_, _, h)| h.len()).max().unwrap_or(0);
    let steps: Vec<f64> = (1..=max_steps).map(|i| i as f64).collect();
    let mut by_time = Vec::new();
    let mut by_step = Vec::new();
    for &m in methods {
        let runs = runs_of(m);
        by_time.push(Band {
            name: m.name(),
            points: band(&runs, &grid, |h, t| at_time(h, t, |m| m.validation_fitness)),
        });
        by_step.push(Band {
            name: m.name(),
            points: band(&runs, &steps, |h, i| {
                h.get(i as usize - 1).map(|m| m.validation_fitness)
            }),
        });
    }
    band_chart(
        &dir.join("fitness-time.png"),
        &format!("{scenario}: team fitness against wall time"),
        "seconds of training",
        "team fitness (held-out)",
        &by_time,
        &lines,
    )?;
    band_chart(
        &dir.join("fitness-steps.png"),
        &format!("{scenario}: team fitness against ecological steps"),
        "ecological step",
        "team fitness (held-out)",
        &by_step,
        &lines,
    )?;
    if adapt {
        // mu through the stages, the mean over seeds of each method.
        for &m in methods {
            let runs = runs_of(m);
            let mean_mu = |f: fn(&Metrics) -> f64| -> Vec<(f64, f64)> {
                band(&runs, &steps, |h, i| h.get(i as usize - 1).map(f))
                    .into_iter()
                    .map(|p| (p.0, p.1))
                    .collect()
            };
            line_chart(
                &dir.join(format!("mu-{}.png", m.name())),
                &format!("adapt: team composition mu, {}", m.name()),
                "ecological step",
                "mu (mean over seeds)",
                &[
                    Series::new("rover", mean_mu(|m| m.mu_rover)),
                    Series::new("drone", mean_mu(|m| m.mu_drone)),
                    Series::new("comms", mean_mu(|m| m.mu_comms)),
                ],
            )?;
        }
    }
    Ok(())
}

/// The markdown table of one scenario: each method over its seeds, then the scripted teams.
fn table(
    scenario: &str,
    stage: usize,
    scored: &[Scored],
    levels: &[(&str, f64, f64, f64)],
    methods: &[Method],
) -> String {
    let oracle = levels
        .iter()
        .find(|l| l.0 == "oracle")
        .map_or(f64::NAN, |l| l.1);
    let mut t = format!(
        "## {scenario}{}\n\n| team | seeds | team fitness, mean ± sd over seeds | worst seed | fraction of oracle | POIs visited | rovers / drones / comms | steps |\n|---|---|---|---|---|---|---|---|\n",
        if scenario == "adapt" {
            format!(" (stage {stage})")
        } else {
            String::new()
        }
    );
    for &m in methods {
        let s: Vec<&Scored> = scored.iter().filter(|s| s.method == m).collect();
        if s.is_empty() {
            continue;
        }
        let n = s.len() as f64;
        let f: Vec<f64> = s.iter().map(|s| s.team_fitness).collect();
        let mean = f.iter().sum::<f64>() / n;
        let sd = (f.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
        let worst = f.iter().copied().fold(f64::INFINITY, f64::min);
        let visited = s.iter().map(|s| s.visited).sum::<f64>() / n;
        let teams: Vec<String> = s
            .iter()
            .map(|s| format!("{}/{}/{}", s.team[0], s.team[1], s.team[2]))
            .collect();
        let steps: Vec<String> = s.iter().map(|s| s.steps.to_string()).collect();
        let _ = writeln!(
            t,
            "| {} | {} | {mean:.1} ± {sd:.1} | {worst:.1} | {:.2} | {visited:.3} | {} | {} |",
            m.name(),
            s.len(),
            mean / oracle,
            teams.join(", "),
            steps.join(", ")
        );
    }
    for (name, f, sd, v) in levels {
        let _ = writeln!(
            t,
            "| {name} (scripted) | - | {f:.1} ± {sd:.1} (over episodes) | - | {:.2} | {v:.3} | default | - |",
            f / oracle
        );
    }
    t.push('\n');
    t
}
