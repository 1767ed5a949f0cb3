//! `mcaa simulate`: episodes with a built-in team, scored.

use super::stats::MeanStd;
use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use env_sim::{EnvBatch, EnvState, PerSpecies, PoiKind, Scenario, Species, TeamSpec};
use learner::{BuiltIn, Player};
use policies::TeamBundle;
use serde::Serialize;
use std::fmt::Write as _;
use std::io::{BufWriter, Write};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct SimulateArgs {
    /// A preset (loose, tight-3, tight-5, tight-7, adapt, classic) or a scenario TOML file.
    #[arg(long)]
    pub scenario: String,
    /// Number of episodes.
    #[arg(long, default_value_t = 100)]
    pub episodes: u64,
    /// Run seed: episode i uses seed S + i. Defaults to the scenario's seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// The built-in team.
    #[arg(long, value_enum, default_value_t = PolicyKind::Greedy)]
    pub policy: PolicyKind,
    /// A frozen team bundle (safetensors) to run instead of a built-in team; the team
    /// composition comes from the bundle.
    #[arg(long, conflicts_with = "policy")]
    pub bundle: Option<PathBuf>,
    /// Stage of a staged scenario (1-based).
    #[arg(long, default_value_t = 1)]
    pub stage: usize,
    /// Print one JSON object on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Write every state of every episode as JSON lines: the `EnvState` fields, then per agent
    /// (in the order of `agents`) the action that produced the state (`actions`, absent on state
    /// 0), the dense reward on it (`reward`) and the credit earned so far (`credit`).
    #[arg(long)]
    pub dump: Option<PathBuf>,
    /// Record every episode to a bag (a rosbag2 directory, created): every topic the simulator
    /// node would publish, `/clock`, `/env/state`, `/env/markers` and each agent's observation
    /// and action, episode after episode.
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Episodes stepped together in one batch. A recording plays one episode at a time: a bag
    /// holds episodes one after another, and each state goes to the bag as it is played.
    #[arg(long, default_value_t = 64)]
    pub batch: usize,
    /// Play some species by a built-in team instead, comma separated SPECIES=POLICY
    /// (`--bundle team.safetensors --species comms=greedy`: learned rovers and drones beside the
    /// greedy stations), to see which species a team loses on.
    #[arg(long, value_delimiter = ',', value_parser = parse_species_policy)]
    pub species: Vec<(Species, PolicyKind)>,
}

fn parse_species_policy(text: &str) -> Result<(Species, PolicyKind), String> {
    let (s, p) = text
        .split_once('=')
        .ok_or_else(|| format!("`{text}` is not SPECIES=POLICY (comms=greedy)"))?;
    let species = Species::from_name(s.trim())
        .ok_or_else(|| format!("`{s}` is no species (rover, drone, comms)"))?;
    let policy = PolicyKind::from_str(p.trim(), false)
        .map_err(|_| format!("`{p}` is no built-in team (random, greedy, greedy-basic, oracle)"))?;
    Ok((species, policy))
}

#[derive(Clone, Copy, Debug, ValueEnum, Serialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum PolicyKind {
    Random,
    Greedy,
    /// The first greedy script, kept for comparison.
    GreedyBasic,
    Oracle,
    /// Set by `--bundle`, not on the command line.
    #[value(skip)]
    Bundle,
}

/// What `simulate` (and `launch`, over DDS) reports.
#[derive(Serialize)]
pub(crate) struct Report {
    pub scenario: String,
    pub stage: usize,
    pub stages: usize,
    pub policy: PolicyKind,
    pub episodes: u64,
    pub seed: u64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bundle: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub run_id: Option<String>,
    /// Species played by a built-in team instead (`--species`), as SPECIES=POLICY.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub species: Vec<String>,
    pub team: TeamSpec,
    pub pois: usize,
    pub team_fitness: MeanStd,
    pub fraction_visited: MeanStd,
    /// What the team took of each kind of POI the scenario has (in-process runs only).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub by_kind: Vec<KindReport>,
    /// Every tenth state and the last: the fraction of each species' agents still active, over
    /// the episodes (in-process runs only).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub active: Vec<ActiveReport>,
}

/// The fraction of each species' agents still active on one state.
#[derive(Serialize)]
pub(crate) struct ActiveReport {
    pub step: usize,
    pub rover: f64,
    pub drone: f64,
    pub comms: f64,
}

fn active_reports(active: &[PerSpecies<f64>]) -> Vec<ActiveReport> {
    let last = active.len().saturating_sub(1);
    active
        .iter()
        .enumerate()
        .filter(|&(t, _)| t % 10 == 0 || t == last)
        .map(|(step, a)| ActiveReport {
            step,
            rover: a[Species::Rover],
            drone: a[Species::Drone],
            comms: a[Species::Comms],
        })
        .collect()
}

/// One kind of POI (`vanilla`, `timed`, `low_power`; a timed low-power POI counts as
/// low-power) over a run's episodes: where a team's points come from and where they are lost.
#[derive(Serialize)]
pub(crate) struct KindReport {
    pub kind: &'static str,
    /// POIs of the kind in an episode.
    pub pois: usize,
    /// The part of the team fitness they gave, per episode.
    pub fitness: MeanStd,
    /// Fraction of them visited.
    pub visited: f64,
    /// Over the visited ones, the best score over the POI's value on the state it was reached:
    /// c / (sum of max(d, 1) over the capturing rovers), 1 when they stood within 1 of it.
    pub closeness: f64,
    /// Over the visited ones, the mean state on which the best score was first reached.
    pub best_step: f64,
}

fn kind_reports(tallies: &[learner::KindTally; PoiKind::COUNT], episodes: u64) -> Vec<KindReport> {
    tallies
        .iter()
        .zip(PoiKind::ALL.map(PoiKind::name))
        .filter(|(t, _)| t.pois > 0)
        .map(|(t, kind)| {
            let per_visit = |x: f64| {
                if t.visited > 0 {
                    x / t.visited as f64
                } else {
                    0.0
                }
            };
            KindReport {
                kind,
                pois: t.pois / episodes.max(1) as usize,
                fitness: MeanStd::of(&t.fitness),
                visited: t.visited as f64 / t.pois as f64,
                closeness: per_visit(t.closeness),
                best_step: per_visit(t.best_step),
            }
        })
        .collect()
}

impl Report {
    /// One JSON object, or the table a person reads.
    pub fn print(&self, json: bool, label: &str) -> Result<()> {
        if json {
            println!("{}", serde_json::to_string(self)?);
            return Ok(());
        }
        println!(
            "scenario {} (stage {}/{}), policy {label}, {} episodes, seeds {}..{}",
            self.scenario,
            self.stage,
            self.stages,
            self.episodes,
            self.seed,
            self.seed.wrapping_add(self.episodes - 1)
        );
        println!("team fitness    {}", self.team_fitness);
        println!(
            "POIs visited    {}  (fraction of {})",
            self.fraction_visited, self.pois
        );
        if !self.by_kind.is_empty() {
            println!("by POI kind     fitness            visited  closeness  best on state");
            for k in &self.by_kind {
                println!(
                    "  {:<9} {:>2}  {:<18} {:<8.3} {:<10.3} {:.1}",
                    k.kind,
                    k.pois,
                    k.fitness.to_string(),
                    k.visited,
                    k.closeness,
                    k.best_step
                );
            }
        }
        if !self.active.is_empty() {
            let row = |name: &str, f: &dyn Fn(&ActiveReport) -> f64| {
                let cells: Vec<String> =
                    self.active.iter().map(|a| format!("{:.2}", f(a))).collect();
                println!("  {name:<9} {}", cells.join("  "));
            };
            let steps: Vec<String> = self
                .active
                .iter()
                .map(|a| format!("{:>4}", a.step))
                .collect();
            println!("active on state {}", steps.join("  "));
            row("rovers", &|a| a.rover);
            row("drones", &|a| a.drone);
            row("comms", &|a| a.comms);
        }
        Ok(())
    }
}

/// One line of `--dump`: a state, and what a checker needs to replay the step that produced it.
#[derive(Serialize)]
pub(crate) struct DumpLine {
    #[serde(flatten)]
    pub state: EnvState,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub actions: Option<Vec<[f32; 3]>>,
    pub reward: Vec<f32>,
    pub credit: Vec<f64>,
}

impl DumpLine {
    /// The line of episode `e` of `batch`, numbered `episode`. `action(k, s, i)` is the action
    /// that produced the state of the `k`-th agent in agent order (species `s`, row `i` of the
    /// batch); `None` on state 0. `simulate` reads the batch's action buffer, `launch` the
    /// actions received over DDS: one line format, written by this function alone.
    pub(crate) fn new(
        batch: &EnvBatch,
        out: &env_sim::StepOutput,
        e: usize,
        episode: u32,
        action: Option<impl Fn(usize, Species, usize) -> [f32; 3]>,
    ) -> DumpLine {
        let credit = batch.individual_fitness(e);
        let mut line = DumpLine {
            state: batch.snapshot(e, episode),
            actions: action.is_some().then(Vec::new),
            reward: Vec::new(),
            credit: Vec::new(),
        };
        let mut k = 0;
        for s in Species::ALL {
            let r = batch.range(s, e);
            for i in r.clone() {
                if let (Some(action), Some(a)) = (&action, line.actions.as_mut()) {
                    a.push(action(k, s, i));
                }
                line.reward.push(out.reward[s][i]);
                line.credit.push(credit[s][i - r.start]);
                k += 1;
            }
        }
        line
    }
}

/// A recorder into `dir` when one is asked for, its bag saying what it records.
pub(crate) fn recorder(
    dir: &Option<PathBuf>,
    full: &Scenario,
    stage_scenario: &Scenario,
    stage: usize,
    policy: &str,
    seed: u64,
    command: &str,
) -> Result<Option<bags::EpisodeRecorder>> {
    let Some(dir) = dir else { return Ok(None) };
    let info = bags::RunInfo {
        scenario_toml: stage_scenario.to_toml(),
        scenario: full.name.clone(),
        stage,
        policy: policy.into(),
        seed,
        recorder: format!("mcaa {command}"),
    };
    Ok(Some(bags::EpisodeRecorder::create(dir, &info)?))
}

/// The scenario named on the command line and its `stage` (1-based): (the whole, the stage).
pub(crate) fn load_stage(name: &str, stage: usize) -> Result<(Scenario, Scenario)> {
    let full = Scenario::load(name)?;
    if stage == 0 {
        bail!("--stage counts from 1");
    }
    let scenario = full.stage(stage - 1)?;
    Ok((full, scenario))
}

pub fn run(args: SimulateArgs) -> Result<()> {
    let (report, label) = play(&args)?;
    report.print(args.json, &label)
}

/// Plays and scores the episodes (dumping and recording them as asked); the report and the
/// team's label.
pub(crate) fn play(args: &SimulateArgs) -> Result<(Report, String)> {
    let (full, scenario) = load_stage(&args.scenario, args.stage)?;
    if args.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    if args.batch == 0 {
        bail!("--batch must be at least 1");
    }
    let seed = args.seed.unwrap_or(scenario.seed);
    let bundle = match &args.bundle {
        Some(p) => {
            let b = TeamBundle::load(p)?;
            b.check_fits(&scenario)?;
            Some(b)
        }
        None => None,
    };
    let policy_kind = if bundle.is_some() {
        PolicyKind::Bundle
    } else {
        args.policy
    };
    let mut dump = match &args.dump {
        Some(p) => Some(BufWriter::new(
            std::fs::File::create(p).with_context(|| format!("cannot create {}", p.display()))?,
        )),
        None => None,
    };

    let mut label = match &args.bundle {
        Some(p) => format!("bundle {}", p.display()),
        None => kind_name(args.policy),
    };
    for (s, kind) in &args.species {
        write!(label, ", {s}: {}", kind_name(*kind))?;
    }
    let mut recorder = recorder(
        &args.record,
        &full,
        &scenario,
        args.stage,
        &label,
        seed,
        "simulate",
    )?;
    let swaps: Vec<(Species, BuiltIn)> = args
        .species
        .iter()
        .map(|&(s, kind)| (s, built_in(kind)))
        .collect();
    let what = learner::Play {
        scenario: &scenario,
        player: match &bundle {
            Some(b) => Player::Bundle(b),
            None => Player::BuiltIn(built_in(args.policy)),
        },
        swaps: &swaps,
        episodes: args.episodes,
        seed,
        // A recording plays one episode at a time.
        batch: if recorder.is_some() { 1 } else { args.batch },
    };
    let mut io_error = None;
    let mut record_error = None;
    let played = learner::play(&what, |played, first| {
        if let (Some(r), None) = (recorder.as_mut(), &record_error) {
            let frame = msgs::Frame::of(
                played.batch,
                played.out,
                0,
                first as u32,
                &scenario,
                played.actions,
            );
            if let Err(e) = r.record(frame.as_ref()) {
                record_error = Some(e);
            }
        }
        if let (Some(w), None) = (dump.as_mut(), &io_error) {
            for e in 0..played.batch.episodes() {
                let buffer = played.actions.map(|all| {
                    move |_, s: Species, i: usize| -> [f32; 3] {
                        all[s][i * 3..i * 3 + 3].try_into().unwrap()
                    }
                });
                let line = DumpLine::new(
                    played.batch,
                    played.out,
                    e,
                    (first + e as u64) as u32,
                    buffer,
                );
                let r = serde_json::to_writer(&mut *w, &line)
                    .map_err(std::io::Error::from)
                    .and_then(|_| w.write_all(b"\n"));
                if let Err(err) = r {
                    io_error = Some(err);
                    break;
                }
            }
        }
    })?;
    if let Some(err) = io_error {
        return Err(err).context("cannot write the dump");
    }
    if let Some(e) = record_error {
        return Err(e).context("cannot record the bag");
    }
    if let Some(mut w) = dump {
        w.flush().context("cannot write the dump")?;
    }
    if let Some(r) = recorder {
        r.finish()?;
    }
    let team = played.team;

    let report = Report {
        scenario: full.name.clone(),
        stage: args.stage,
        stages: full.stage_count(),
        policy: policy_kind,
        episodes: args.episodes,
        seed,
        bundle: args.bundle.as_ref().map(|p| p.display().to_string()),
        run_id: bundle.as_ref().map(|b| b.meta.run_id.clone()),
        species: args
            .species
            .iter()
            .map(|(s, k)| format!("{s}={}", kind_name(*k)))
            .collect(),
        team,
        pois: scenario.poi_count(),
        team_fitness: MeanStd::of(&played.fitness),
        fraction_visited: MeanStd::of(&played.visited),
        by_kind: kind_reports(&played.kinds, args.episodes),
        active: active_reports(&played.active),
    };
    Ok((report, label))
}

/// The library's built-in team of a kind (`Bundle` is never asked for one: the oracle).
fn built_in(kind: PolicyKind) -> BuiltIn {
    match kind {
        PolicyKind::Random => BuiltIn::Random,
        PolicyKind::Greedy => BuiltIn::Greedy,
        PolicyKind::GreedyBasic => BuiltIn::GreedyBasic,
        PolicyKind::Oracle | PolicyKind::Bundle => BuiltIn::Oracle,
    }
}

fn kind_name(kind: PolicyKind) -> String {
    kind.to_possible_value()
        .map(|v| v.get_name().to_string())
        .unwrap_or_else(|| "bundle".into())
}
