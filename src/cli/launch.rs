//! `mcaa launch`: a team over DDS on this machine, as a ROS 2 user runs one: the simulator node
//! in this process, the agents as child processes (one per slot, or the team host) or as nodes
//! of this process (`--agents in-process`), the episodes played in lockstep and scored as
//! `simulate` scores them. Every process it started is stopped when it ends: on success, on
//! error and on Ctrl-C.

use super::simulate::{DumpLine, PolicyKind, Report};
use super::stats::MeanStd;
use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use env_sim::episode_seed;
use nodes::{AgentHost, AgentSetup, AgentTimeouts, DdsSettings, Lockstep, SimulatorNode};
use policies::TeamBundle;
use std::io::{BufWriter, Write};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

#[derive(Args, Debug)]
pub struct LaunchArgs {
    #[command(flatten)]
    pub run: RunArgs,
    /// One agent process per slot, one process hosting every slot as its own node, or every
    /// slot a node of this process, on the simulator's participant.
    #[arg(long, value_enum, default_value_t = AgentsMode::Process)]
    pub agents: AgentsMode,
    /// A slot served by an agent outside this command (an rclpy node, a robot): not started
    /// here. Repeat for several.
    #[arg(long)]
    pub external: Vec<String>,
}

/// `mcaa sim`: the simulator node alone; the agents run elsewhere (`mcaa agent`, a launch
/// file, robots).
#[derive(Args, Debug)]
pub struct SimArgs {
    #[command(flatten)]
    pub run: RunArgs,
    /// Once the --episodes are played (0 with --serve: none), wait for `start_episode` and
    /// `reset_episode` requests and play each; Ctrl-C ends and reports.
    #[arg(long)]
    pub serve: bool,
}

/// What the simulator plays and how: the settings `launch` and `sim` share.
#[derive(Args, Debug, Clone)]
pub struct RunArgs {
    /// A preset or a scenario TOML file.
    #[arg(long)]
    pub scenario: String,
    /// The frozen team bundle the agents run.
    #[arg(long)]
    pub bundle: PathBuf,
    #[arg(long, default_value_t = 1)]
    pub episodes: u64,
    /// Run seed: episode i uses seed S + i (as `simulate`). Defaults to the scenario's seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Stage of a staged scenario (1-based).
    #[arg(long, default_value_t = 1)]
    pub stage: usize,
    /// Print one JSON object on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Write every state as JSON lines, as `simulate --dump` does (the actions are those the
    /// simulator applied).
    #[arg(long)]
    pub dump: Option<PathBuf>,
    /// Record every topic the simulator publishes and every action it receives to a bag (a
    /// rosbag2 directory, created), as it goes.
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Seconds the simulator waits for the agents' actions on each state.
    #[arg(long, default_value_t = 2.0)]
    pub step_timeout: f64,
    /// Seconds it waits for every agent on the first state (discovery, process start).
    #[arg(long, default_value_t = 30.0)]
    pub start_timeout: f64,
    /// Missed steps in a row after which an agent counts as lost (inactive).
    #[arg(long, default_value_t = 3)]
    pub max_missed: u32,
    /// Live pacing: states a second of wall-clock time, so that RViz, Foxglove or `ros2 topic
    /// echo` can follow (the lockstep still waits for the team). Default: as fast as the team
    /// answers.
    #[arg(long)]
    pub rate: Option<f64>,
    /// Watchers to wait for before the first state, up to the start timeout, so that they see
    /// the run from its start: subscribers of `/env/state` or `/env/markers` (RViz, Foxglove,
    /// `ros2 topic echo`, `mcaa record`).
    #[arg(long, default_value_t = 0)]
    pub watchers: usize,
    /// The simulation clock: `zero` starts the run's first episode at 0 s (the same run gives
    /// the same stamps); `continue` numbers its episodes on from where the last `continue` run
    /// on this machine left them (kept in `$ROS_HOME/mcaa/next_episode`, `~/.ros` by default),
    /// so that `/clock` never goes back between runs.
    #[arg(long, value_enum, default_value_t = ClockStart::Zero)]
    pub clock: ClockStart,
}

/// Where a run's simulation clock starts.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq, Default)]
pub enum ClockStart {
    #[default]
    Zero,
    Continue,
}

/// The file a `--clock continue` run reads its first episode number from and leaves the next
/// one in.
fn clock_file() -> Option<PathBuf> {
    let home = std::env::var_os("ROS_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".ros")))?;
    Some(home.join("mcaa").join("next_episode"))
}

/// The first episode number of a `--clock continue` run (0 when no run left one).
fn read_next_episode(path: &std::path::Path) -> Result<u32> {
    match std::fs::read_to_string(path) {
        Ok(text) => text.trim().parse::<u32>().with_context(|| {
            format!(
                "{}: expected an episode number, found {text:?}",
                path.display()
            )
        }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(0),
        Err(e) => Err(e).with_context(|| format!("cannot read {}", path.display())),
    }
}

/// Leaves `next` for the next `--clock continue` run (written whole, then renamed, so that a
/// run stopped midway never leaves half a number).
fn write_next_episode(path: &std::path::Path, next: u32) -> Result<()> {
    let dir = path.parent().expect("a file in a directory");
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, format!("{next}\n"))
        .and_then(|_| std::fs::rename(&tmp, path))
        .with_context(|| format!("cannot write {}", path.display()))
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum AgentsMode {
    /// A child process per slot.
    Process,
    /// One child process (the team host) serving every slot, each its own node.
    Host,
    /// Every slot a node of this process, beside the simulator's: one DDS participant for the
    /// process, as rcl makes one a context, so the samples between them go through the
    /// participant's own cache, never a socket (a composed container, in ROS terms). Peers
    /// elsewhere see the same nodes and topics.
    InProcess,
}

impl AgentsMode {
    pub fn describe(self) -> &'static str {
        match self {
            AgentsMode::Process => "a process per agent",
            AgentsMode::Host => "team host",
            AgentsMode::InProcess => "agents in this process",
        }
    }
}

/// The agent nodes served from this process ([`AgentsMode::InProcess`]), on a thread of their
/// own; dropped, it stops them and waits for them.
struct InProcessTeam {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<Result<nodes::AgentExit, nodes::Error>>>,
}

impl InProcessTeam {
    fn start(
        ctx: &ros2_client::Context,
        run: &RunArgs,
        slots: &[String],
        bundle: &TeamBundle,
    ) -> Result<InProcessTeam> {
        // Nothing of theirs ends on a timeout: they stop when the run does.
        let forever = Duration::from_secs(365 * 24 * 3600);
        let setup = AgentSetup {
            ros: nodes::RosArgs::default(),
            bundle_path: run.bundle.display().to_string(),
            timeouts: AgentTimeouts {
                start: forever,
                idle: forever,
            },
            managed: false,
        };
        let mut host = AgentHost::with_ros(ctx, bundle, slots, &setup)?;
        let stop = Arc::new(AtomicBool::new(false));
        let s = stop.clone();
        let thread = std::thread::Builder::new()
            .name("mcaa-agents".into())
            .spawn(move || host.run(&s, setup.timeouts))
            .context("cannot start the agents' thread")?;
        Ok(InProcessTeam {
            stop,
            thread: Some(thread),
        })
    }
}

impl Drop for InProcessTeam {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            match t.join() {
                Ok(Ok(_)) => {}
                Ok(Err(e)) => tracing::warn!("the agents in this process stopped: {e}"),
                Err(_) => tracing::warn!("the agents' thread panicked"),
            }
        }
    }
}

/// The child processes; dropped, it asks each to stop (SIGTERM), then kills what is left.
struct Children(Vec<(String, Child)>);

impl Drop for Children {
    fn drop(&mut self) {
        for (_, c) in &mut self.0 {
            // SAFETY: plain signal to a child we started and have not reaped.
            unsafe { libc::kill(c.id() as libc::pid_t, libc::SIGTERM) };
        }
        let deadline = Instant::now() + Duration::from_secs(3);
        for (name, c) in &mut self.0 {
            loop {
                match c.try_wait() {
                    Ok(Some(_)) => break,
                    Ok(None) if Instant::now() < deadline => {
                        std::thread::sleep(Duration::from_millis(20))
                    }
                    _ => {
                        tracing::warn!("{name} did not stop: killed");
                        let _ = c.kill();
                        let _ = c.wait();
                        break;
                    }
                }
            }
        }
    }
}

/// Which agents `launch` starts: the mode and the slots served from outside.
#[derive(Clone, Copy, Debug)]
struct Team<'a> {
    mode: AgentsMode,
    external: &'a [String],
}

impl Team<'_> {
    /// The bundle's slots this launch plays itself: every one not left to an outside node.
    fn own_slots(&self, bundle: &TeamBundle) -> Vec<String> {
        bundle
            .meta
            .slots
            .iter()
            .map(|s| s.agent_id.clone())
            .filter(|s| !self.external.contains(s))
            .collect()
    }
}

fn spawn_agents(run: &RunArgs, team: Team<'_>, bundle: &TeamBundle) -> Result<Children> {
    let exe = std::env::current_exe().context("cannot find the mcaa binary")?;
    let ours = team.own_slots(bundle);
    let groups: Vec<Vec<String>> = match team.mode {
        AgentsMode::Host if team.external.is_empty() => vec![vec![]],
        AgentsMode::Host if ours.is_empty() => vec![],
        AgentsMode::Host => vec![ours],
        AgentsMode::Process => ours.into_iter().map(|s| vec![s]).collect(),
        AgentsMode::InProcess => vec![],
    };
    let mut children = Children(Vec::new());
    for slots in groups {
        let mut cmd = Command::new(&exe);
        cmd.arg("agent").arg("--bundle").arg(&run.bundle);
        for s in &slots {
            cmd.arg("--slot").arg(s);
        }
        // The agents' own chatter stays out of the report unless the user asks for it.
        if std::env::var_os("RUST_LOG").is_none() {
            cmd.env("RUST_LOG", "warn,rustdds=off,ros2_client=error");
        }
        cmd.stdin(Stdio::null()).stdout(Stdio::null());
        let name = if slots.len() != 1 {
            "team host".to_string()
        } else {
            slots.join(",")
        };
        let child = cmd
            .spawn()
            .with_context(|| format!("cannot start the agent process for {name}"))?;
        children.0.push((name, child));
    }
    Ok(children)
}

pub fn run(args: LaunchArgs, ros: nodes::RosArgs) -> Result<()> {
    let team = Team {
        mode: args.agents,
        external: &args.external,
    };
    let report = play_with(&args.run, Some(team), false, &ros)?;
    report.print(
        args.run.json,
        &format!(
            "bundle {} over DDS ({})",
            args.run.bundle.display(),
            args.agents.describe()
        ),
    )
}

/// `mcaa sim`: the simulator node alone, serving its episodes to agents started elsewhere.
pub fn run_sim(args: SimArgs, ros: nodes::RosArgs) -> Result<()> {
    let report = play_with(&args.run, None, args.serve, &ros)?;
    report.print(
        args.run.json,
        &format!(
            "bundle {}'s team over DDS (the simulator node; agents started elsewhere)",
            args.run.bundle.display()
        ),
    )
}

/// Plays the episodes over DDS (dumping and recording them as asked) and scores them.
pub(crate) fn play(args: &LaunchArgs) -> Result<Report> {
    let team = Team {
        mode: args.agents,
        external: &args.external,
    };
    play_with(&args.run, Some(team), false, &nodes::RosArgs::default())
}

/// [`play`], the simulator node moved and remapped as the ROS arguments `ros` say; `team`:
/// the agents to start (none: they run elsewhere); `serve`: after the episodes, play those the
/// start and reset services ask for until Ctrl-C.
fn play_with(
    args: &RunArgs,
    team: Option<Team<'_>>,
    serve: bool,
    ros: &nodes::RosArgs,
) -> Result<Report> {
    let (full, scenario) = super::simulate::load_stage(&args.scenario, args.stage)?;
    if args.episodes == 0 && !serve {
        bail!("--episodes must be at least 1 (or 0 with --serve)");
    }
    for (name, v) in [
        ("--step-timeout", args.step_timeout),
        ("--start-timeout", args.start_timeout),
    ] {
        if !(v.is_finite() && v > 0.0) {
            bail!("{name} must be a positive number of seconds");
        }
    }
    let bundle = TeamBundle::load(&args.bundle)?;
    bundle.check_fits(&scenario)?;
    for x in team.map_or(&[][..], |t| t.external) {
        if !bundle.meta.slots.iter().any(|s| &s.agent_id == x) {
            bail!("--external {x}: the bundle has no such slot");
        }
    }
    let team_spec = bundle.team();
    let seed = args.seed.unwrap_or(scenario.seed);
    let settings = DdsSettings::from_env()?.in_enclave(ros.enclave.as_deref())?;
    let stop = nodes::stop_on_signals();
    let ctx = settings.context()?;
    let lockstep = Lockstep {
        start_timeout: Duration::from_secs_f64(args.start_timeout),
        step_timeout: Duration::from_secs_f64(args.step_timeout),
        max_missed: args.max_missed.max(1),
        watchers: args.watchers,
        ..Lockstep::default()
    };
    let lockstep = match args.rate {
        Some(hz) => lockstep.with_rate(hz).context("--rate")?,
        None => lockstep,
    };
    let mut sim = SimulatorNode::with_ros(&ctx, &scenario, team_spec, lockstep, ros)?;
    sim.set_run_seed(seed);
    let clock_file = match args.clock {
        ClockStart::Zero => None,
        ClockStart::Continue => {
            let path =
                clock_file().context("--clock continue: neither ROS_HOME nor HOME is set")?;
            sim.set_first_episode(read_next_episode(&path)?);
            tracing::info!("clock continues from episode {}", sim.episodes_played());
            Some(path)
        }
    };
    let mut dump = match &args.dump {
        Some(p) => Some(BufWriter::new(
            std::fs::File::create(p).with_context(|| format!("cannot create {}", p.display()))?,
        )),
        None => None,
    };
    let policy = format!("bundle {}", args.bundle.display());
    let mut recorder = super::simulate::recorder(
        &args.record,
        &full,
        &scenario,
        args.stage,
        &policy,
        seed,
        "launch",
    )?;
    let mut record_error: Option<bags::BagError> = None;
    let _children = match team {
        Some(t) => spawn_agents(args, t, &bundle)?,
        None => Children(Vec::new()),
    };
    let _in_process = match team {
        Some(t) if t.mode == AgentsMode::InProcess => {
            let ours = t.own_slots(&bundle);
            (!ours.is_empty())
                .then(|| InProcessTeam::start(&ctx, args, &ours, &bundle))
                .transpose()?
        }
        _ => None,
    };
    tracing::info!(
        domain = settings.domain_id,
        "simulator up, {} agents ({})",
        team_spec.total(),
        team.map_or("started elsewhere".to_string(), |t| format!("{:?}", t.mode))
    );
    let (mut fitness, mut visited) = (Vec::new(), Vec::new());
    let mut io_error: Option<std::io::Error> = None;
    for i in 0.. {
        // The run's own episodes first (a reset asked during one replaces the next one's
        // seed), then, serving, those the services ask for.
        let episode_seed = if i < args.episodes {
            sim.take_queued().unwrap_or_else(|| episode_seed(seed, i))
        } else if serve {
            match sim.next_requested(&stop) {
                Ok(s) => s,
                Err(nodes::Error::Interrupted) => break,
                Err(e) => return Err(e.into()),
            }
        } else {
            break;
        };
        let played = sim.run_episode(episode_seed, &stop, |p| {
            if let (Some(r), None) = (recorder.as_mut(), &record_error)
                && let Err(e) = r.record(p.frame)
            {
                record_error = Some(e);
            }
            let Some(w) = dump.as_mut() else { return };
            if io_error.is_some() {
                return;
            }
            // What the simulator applied: an inactive agent's answer moved nothing.
            let (received, acting) = (p.frame.actions, p.acting);
            let applied = (p.batch.t() > 0).then_some(|k: usize, _, _| {
                received[k]
                    .as_ref()
                    .filter(|_| acting[k])
                    .map(|m| [m.data[0], m.data[1], m.data[2]])
                    .unwrap_or([0.0; 3])
            });
            let line = DumpLine::new(p.batch, p.out, 0, p.frame.state.episode, applied);
            let r = serde_json::to_writer(&mut *w, &line)
                .map_err(std::io::Error::from)
                .and_then(|_| w.write_all(b"\n"));
            if let Err(e) = r {
                io_error = Some(e);
            }
        });
        let score = match played {
            // Serving, Ctrl-C ends the run with what was played.
            Err(nodes::Error::Interrupted) if serve => break,
            Err(nodes::Error::Interrupted) => bail!("interrupted"),
            r => r?,
        };
        if let Some(e) = io_error.take() {
            return Err(e).context("cannot write the dump");
        }
        if let Some(e) = record_error.take() {
            return Err(e).context("cannot record the bag");
        }
        if let Some(path) = &clock_file {
            write_next_episode(path, sim.episodes_played())?;
        }
        fitness.push(score.team_fitness);
        visited.push(score.fraction_visited());
    }
    if let Some(mut w) = dump {
        w.flush().context("cannot write the dump")?;
    }
    if let Some(r) = recorder {
        r.finish().context("cannot finish the bag")?;
    }
    let report = Report {
        scenario: full.name.clone(),
        stage: args.stage,
        stages: full.stage_count(),
        policy: PolicyKind::Bundle,
        episodes: fitness.len() as u64,
        seed,
        bundle: Some(args.bundle.display().to_string()),
        run_id: Some(bundle.meta.run_id.clone()),
        species: Vec::new(),
        team: team_spec,
        pois: scenario.poi_count(),
        team_fitness: MeanStd::of(&fitness),
        fraction_visited: MeanStd::of(&visited),
        by_kind: Vec::new(),
        active: Vec::new(),
    };
    Ok(report)
}
