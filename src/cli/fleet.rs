//! `mcaa fleet`: a team drives robots in wall time, poses in over DDS, velocity commands out;
//! `mcaa fleet-sim`: kinematic robots in wall time that publish odometry and take velocity
//! commands, to drive in tests and benchmarks. The control cycle itself (team, controller,
//! safety, watchdog) is the `fleet` crate's [`fleet::FleetRuntime`]; this file is its I/O.

use anyhow::{Context, Result, bail};
use clap::Args;
use fleet::{
    Command as CmdKind, FleetFile, FleetRuntime, FleetTeam, KinematicRobot, Pose2, PoseSource,
    Twist2,
};
use msgs::geometry_msgs::{PoseStamped, Quaternion, Twist, TwistStamped, Vector3};
use msgs::nav_msgs::Odometry;
use msgs::std_msgs::{Bool, Header};
use nodes::topics;
use std::collections::VecDeque;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// `mcaa fleet`'s SROS2 enclave unless told otherwise (`mcaa keystore --fleet` makes it).
pub const FLEET_ENCLAVE: &str = "/mcaa_fleet";
/// `mcaa fleet-sim`'s.
pub const FLEET_SIM_ENCLAVE: &str = "/mcaa_fleet_sim";
/// Where a detector reports POIs (`geometry_msgs/PointStamped`, the fleet's frame), for a fleet
/// file with `detections`.
pub const POI_DETECTIONS: &str = "/fleet/poi_detections";

#[derive(Args, Debug)]
pub struct FleetArgs {
    /// The fleet file (YAML): robots and their slots, frame, limits, safety, POIs.
    #[arg(long)]
    pub fleet: PathBuf,
    /// The SROS2 enclave under DDS security (`ROS_SECURITY_ENABLE=true`; the variable
    /// ROS_SECURITY_ENCLAVE_OVERRIDE wins over it).
    #[arg(long, default_value = FLEET_ENCLAVE)]
    pub enclave: String,
    /// The team bundle to play.
    #[arg(long, conflicts_with = "policy")]
    pub bundle: Option<PathBuf>,
    /// A built-in team instead of a bundle: greedy, greedy-basic.
    #[arg(long)]
    pub policy: Option<String>,
    /// The episode seed, in place of the fleet file's `pois: { seed }`.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Record the episode into this bag directory (`mcaa bag eval` scores it).
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Seconds to wait for every robot's first pose.
    #[arg(long, default_value_t = 30.0)]
    pub start_timeout: f64,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
    /// Write every command sent into this file, one JSON line each: the time (seconds from the
    /// start), the robot, the command, and whether the team was playing (false before the first
    /// policy step and after the last).
    #[arg(long)]
    pub command_log: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct FleetSimArgs {
    /// The fleet file whose robots to simulate (names, bases).
    #[arg(long)]
    pub fleet: PathBuf,
    /// The SROS2 enclave under DDS security (`ROS_SECURITY_ENABLE=true`; the variable
    /// ROS_SECURITY_ENCLAVE_OVERRIDE wins over it).
    #[arg(long, default_value = FLEET_SIM_ENCLAVE)]
    pub enclave: String,
    /// Start where the simulator starts the agents of this episode seed (default: the file's
    /// `pois: { seed }`, else 0).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Odometry messages per second, per robot.
    #[arg(long, default_value_t = 50.0)]
    pub odom_rate: f64,
    /// Standard deviation of the noise on each published position, world units.
    #[arg(long, default_value_t = 0.0)]
    pub pose_noise: f64,
    /// Seconds between a command's arrival and its effect.
    #[arg(long, default_value_t = 0.0)]
    pub latency: f64,
    /// Fraction of odometry and command messages lost.
    #[arg(long, default_value_t = 0.0)]
    pub drop: f64,
    /// Robots (by name) that die, and when: `NAME@SECONDS`, repeatable. A dead robot stops
    /// publishing and moving.
    #[arg(long = "kill", value_name = "NAME@SECONDS")]
    pub kills: Vec<String>,
    /// Stop after this many seconds.
    #[arg(long, default_value_t = 3600.0)]
    pub duration: f64,
    /// The noise's and drops' seed.
    #[arg(long, default_value_t = 1)]
    pub noise_seed: u64,
    /// Robots (by name) not to simulate: another process drives them (an rclpy robot, a real
    /// one). Each one's start pose is printed on stdout as one JSON line.
    #[arg(long = "except", value_name = "NAME")]
    pub except: Vec<String>,
    /// Write the robots' true separation (not the noisy poses it publishes) into this file as
    /// JSON when it stops: the closest two robots ever came, and how often a pair that was
    /// `min_separation` apart came closer. Ground robots only against ground robots, drones
    /// against drones; and the commands that reached the robots and the path they covered
    /// (map units).
    #[arg(long)]
    pub truth: Option<PathBuf>,
    /// Robots (by name) whose poses go out in the frame `odom` instead of the fleet's: a
    /// misconfigured driver, which the fleet must refuse.
    #[arg(long = "wrong-frame", value_name = "NAME")]
    pub wrong_frame: Vec<String>,
}

/// The summary `mcaa fleet` prints.
#[derive(serde::Serialize, Debug)]
struct Summary {
    team_fitness: f64,
    steps: u32,
    seed: u64,
    min_distance: f64,
    separation_violations: u64,
    watchdog_halts: u64,
    poses_refused: u64,
    /// POIs a detector added (`/fleet/poi_detections`), and its reports refused.
    pois_detected: u32,
    detections_refused: u32,
    wall_seconds: f64,
    step_period_measured: f64,
}

fn stamp(t: f64) -> msgs::builtin_interfaces::Time {
    msgs::builtin_interfaces::Time {
        sec: t.floor() as i32,
        nanosec: ((t - t.floor()) * 1e9) as u32,
    }
}

fn wall_now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

enum PoseSub {
    Odom(ros2_client::Subscription<Odometry>),
    Mocap(ros2_client::Subscription<PoseStamped>),
}

enum CmdPub {
    Twist(ros2_client::Publisher<Twist>),
    Stamped(ros2_client::Publisher<TwistStamped>),
}

impl CmdPub {
    /// Sends `t`, stamped `at` when the fleet file asks for `TwistStamped`.
    fn send(&self, t: Twist, at: msgs::builtin_interfaces::Time) -> Result<()> {
        let patience = Duration::from_millis(5);
        match self {
            CmdPub::Twist(p) => topics::publish(p, t, patience)?,
            CmdPub::Stamped(p) => topics::publish(
                p,
                TwistStamped {
                    header: Header {
                        stamp: at,
                        frame_id: String::new(),
                    },
                    twist: t,
                },
                patience,
            )?,
        }
        Ok(())
    }
}

fn twist(c: &Twist2) -> Twist {
    Twist {
        linear: Vector3 {
            x: c.linear[0],
            y: c.linear[1],
            z: 0.0,
        },
        angular: Vector3 {
            x: 0.0,
            y: 0.0,
            z: c.angular,
        },
    }
}

pub fn run_fleet(args: FleetArgs) -> Result<()> {
    let file = FleetFile::load(&args.fleet)?;
    let scenario = file.scenario.clone();
    let (team, label) = match (&args.bundle, &args.policy) {
        (Some(b), _) => {
            let bundle = policies::TeamBundle::load(b)?;
            let name = b.display().to_string();
            (FleetTeam::new(&file, &bundle, &name, args.seed)?, name)
        }
        (None, Some(p)) => {
            let policy: Box<dyn env_sim::scripted::TeamPolicy> = match p.as_str() {
                "greedy" => Box::new(env_sim::scripted::GreedyTeam::new(&scenario)),
                "greedy-basic" => Box::new(env_sim::scripted::GreedyBasicTeam::new(&scenario)),
                other => bail!("--policy {other}: a fleet plays greedy or greedy-basic"),
            };
            (FleetTeam::scripted(&file, policy, p, args.seed)?, p.clone())
        }
        (None, None) => bail!("give --bundle or --policy"),
    };
    let seed = team.seed();
    let mut runtime = FleetRuntime::new(&file, team);

    let ctx = nodes::DdsSettings::from_env()?
        .in_enclave(Some(&args.enclave))?
        .context()?;
    let mut node = topics::new_node(&ctx, "/", "mcaa_fleet")?;
    let mut poses = Vec::new();
    let mut cmds = Vec::new();
    for r in &file.robots {
        poses.push(match r.pose_source {
            PoseSource::Odometry => PoseSub::Odom(topics::subscription(
                &mut node,
                &format!("/{}/odom", r.name),
            )?),
            PoseSource::Mocap => PoseSub::Mocap(topics::subscription(
                &mut node,
                &format!("/{}/pose", r.name),
            )?),
        });
        let topic = format!("/{}/cmd_vel", r.name);
        cmds.push(match file.command {
            CmdKind::Twist => CmdPub::Twist(topics::publisher(&mut node, &topic)?),
            CmdKind::TwistStamped => CmdPub::Stamped(topics::publisher(&mut node, &topic)?),
        });
    }
    // Batteries, for the robots that report one.
    let mut batteries = Vec::new();
    for (k, r) in file.robots.iter().enumerate() {
        if r.battery {
            let topic = format!("/{}/battery_state", r.name);
            batteries.push((
                k,
                topics::subscription::<msgs::sensor_msgs::BatteryState>(&mut node, &topic)?,
            ));
        }
    }
    let detections =
        topics::subscription::<msgs::geometry_msgs::PointStamped>(&mut node, POI_DETECTIONS)?;
    let (mut placed, mut detections_refused) = (0u32, 0u32);
    let estop_sub = topics::subscription::<Bool>(&mut node, "/fleet/emergency_stop")?;
    let estop_srv = topics::server::<msgs::std_srvs::SetBool>(&mut node, "/fleet/emergency_stop")?;
    let state_pub = topics::publisher::<msgs::mcaa_msgs::EnvState>(&mut node, topics::ENV_STATE)?;
    let markers_pub =
        topics::publisher::<msgs::visualization_msgs::MarkerArray>(&mut node, topics::ENV_MARKERS)?;
    let mut recorder = super::simulate::recorder(
        &args.record,
        &scenario,
        team_scenario(&runtime),
        1,
        &label,
        seed,
        "fleet",
    )?;

    let mut command_log = match &args.command_log {
        Some(p) => Some(std::io::BufWriter::new(
            std::fs::File::create(p).with_context(|| format!("cannot create {}", p.display()))?,
        )),
        None => None,
    };
    let period = 1.0 / file.control_rate;
    let t0 = Instant::now();
    let clock = |t0: Instant| t0.elapsed().as_secs_f64();
    let mut commands = Vec::new();
    let mut refused_logged = vec![0u32; file.robots.len()];
    let mut step_times = Vec::new();
    let mut next = 0.0;
    let frame_id = file.frame.frame_id.clone();
    loop {
        let now = clock(t0);
        for (k, sub) in poses.iter().enumerate() {
            loop {
                let (pose, frame) = match sub {
                    PoseSub::Odom(s) => match s.take() {
                        Ok(Some((m, _))) => (m.pose.pose, m.header.frame_id),
                        _ => break,
                    },
                    PoseSub::Mocap(s) => match s.take() {
                        Ok(Some((m, _))) => (m.pose, m.header.frame_id),
                        _ => break,
                    },
                };
                let robot = &file.robots[k].name;
                if frame != frame_id {
                    if refused_logged[k] < 3 {
                        tracing::warn!(
                            "{robot}: refused a pose in frame `{frame}`: the fleet's frame is `{frame_id}`"
                        );
                        refused_logged[k] += 1;
                    }
                    continue;
                }
                let p = Pose2 {
                    x: pose.position.x,
                    y: pose.position.y,
                    yaw: pose.orientation.yaw(),
                };
                runtime.height(k, pose.position.z);
                if let Err(why) = runtime.pose(k, p, now)
                    && refused_logged[k] < 3
                {
                    tracing::warn!("{robot}: refused {why}");
                    refused_logged[k] += 1;
                }
            }
        }
        for (k, sub) in &batteries {
            while let Ok(Some((m, _))) = sub.take() {
                if m.percentage.is_finite() && (0.0..=1.0).contains(&m.percentage) {
                    runtime.battery(*k, m.percentage);
                } else if refused_logged[*k] < 3 {
                    tracing::warn!(
                        "{}: refused a battery percentage of {} (want 0 to 1)",
                        file.robots[*k].name,
                        m.percentage
                    );
                    refused_logged[*k] += 1;
                }
            }
        }
        while let Ok(Some((m, _))) = detections.take() {
            let at = [m.point.x, m.point.y];
            let taken = if m.header.frame_id != frame_id {
                Err(format!(
                    "a detection in frame `{}`: the fleet's frame is `{frame_id}`",
                    m.header.frame_id
                ))
            } else {
                runtime.detect(at).map_err(|why| why.to_string())
            };
            match taken {
                Ok(fleet::Detection::Placed { poi }) => {
                    placed += 1;
                    tracing::info!("detection at {at:?} m: POI {poi} placed");
                }
                Ok(fleet::Detection::Known { .. }) => {}
                Err(why) => {
                    if detections_refused < 3 {
                        tracing::warn!("refused {why}");
                    }
                    detections_refused += 1;
                }
            }
        }
        while let Ok(Some((m, _))) = estop_sub.take() {
            if m.data != runtime.estop() {
                tracing::warn!("emergency stop {}", if m.data { "ON" } else { "released" });
            }
            runtime.set_estop(m.data);
        }
        for (id, req) in topics::requests(&estop_srv, "emergency_stop") {
            if req.data != runtime.estop() {
                tracing::warn!(
                    "emergency stop {} (service)",
                    if req.data { "ON" } else { "released" }
                );
            }
            runtime.set_estop(req.data);
            let message = if req.data {
                "every robot halted at the next control tick".to_string()
            } else {
                "released".to_string()
            };
            topics::respond(
                &estop_srv,
                "emergency_stop",
                id,
                msgs::std_srvs::SetBoolResponse {
                    success: true,
                    message,
                },
            );
        }
        if !runtime.started() && now > args.start_timeout {
            let missing: Vec<&str> = (0..file.robots.len())
                .filter(|&k| !runtime.fresh(k, now))
                .map(|k| file.robots[k].name.as_str())
                .collect();
            bail!(
                "no pose within {} s from: {}",
                args.start_timeout,
                missing.join(", ")
            );
        }
        let stepped = runtime.tick(now, &mut commands)?;
        let wall = stamp(wall_now());
        if let Some(w) = command_log.as_mut() {
            use std::io::Write;
            let playing = runtime.started();
            for (r, c) in file.robots.iter().zip(&commands) {
                writeln!(
                    w,
                    "{}",
                    serde_json::json!({"t": now, "robot": r.name, "linear": c.linear, "angular": c.angular, "playing": playing})
                )?;
            }
        }
        for (k, (c, p)) in commands.iter().zip(&cmds).enumerate() {
            let mut t = twist(c);
            t.linear.z = runtime.vertical(k);
            p.send(t, wall)?;
        }
        if stepped {
            step_times.push(now);
            let state = runtime.team().state(0);
            let msg = msgs::state_to_msg(&state, wall);
            // The markers in the arena's frame, where RViz shows the robots' own poses.
            let mut markers = msgs::markers::of_state(&msg, team_scenario(&runtime));
            let f = &file.frame;
            msgs::markers::to_frame(
                &mut markers,
                &f.frame_id,
                f.origin,
                f.metres_per_unit,
                f.yaw,
            );
            topics::publish(&state_pub, msg, Duration::from_millis(5))?;
            topics::publish(&markers_pub, markers, Duration::from_millis(5))?;
            if let Some(r) = recorder.as_mut() {
                let (batch, out, actions) = runtime.team().played();
                let acted = (batch.t() > 0).then_some(actions);
                let frame = msgs::Frame::of(batch, out, 0, 0, team_scenario(&runtime), acted);
                r.record(frame.as_ref())?;
            }
        }
        if runtime.is_done() {
            break;
        }
        next += period;
        let sleep = next - clock(t0);
        if sleep > 0.0 {
            std::thread::sleep(Duration::from_secs_f64(sleep));
        } else {
            next = clock(t0);
        }
    }
    // Leave every robot stopped.
    for _ in 0..3 {
        if let Some(w) = command_log.as_mut() {
            use std::io::Write;
            let now = clock(t0);
            for r in &file.robots {
                writeln!(
                    w,
                    "{}",
                    serde_json::json!({"t": now, "robot": r.name, "linear": [0.0, 0.0], "angular": 0.0, "playing": false})
                )?;
            }
        }
        for p in &cmds {
            p.send(twist(&Twist2::ZERO), stamp(wall_now()))?;
        }
        std::thread::sleep(Duration::from_secs_f64(period));
    }
    if let Some(r) = recorder {
        r.finish().context("cannot finish the bag")?;
    }
    if let Some(mut w) = command_log {
        use std::io::Write;
        w.flush()?;
    }
    let state = runtime.team().state(0);
    let log = &runtime.log;
    let measured = if step_times.len() > 1 {
        (step_times[step_times.len() - 1] - step_times[0]) / (step_times.len() - 1) as f64
    } else {
        0.0
    };
    let summary = Summary {
        team_fitness: state.team_fitness,
        steps: state.step,
        seed,
        min_distance: log.min_distance,
        separation_violations: log.separation_violations,
        watchdog_halts: log.watchdog_halts,
        poses_refused: log.poses_refused,
        pois_detected: placed,
        detections_refused,
        wall_seconds: clock(t0),
        step_period_measured: measured,
    };
    if args.json {
        println!("{}", serde_json::to_string(&summary)?);
    } else {
        println!(
            "team fitness {:.2} after {} steps (seed {}); closest robots {:.3} m, {} separation violations, {} watchdog halts, {} poses refused",
            summary.team_fitness,
            summary.steps,
            seed,
            summary.min_distance,
            summary.separation_violations,
            summary.watchdog_halts,
            summary.poses_refused
        );
    }
    Ok(())
}

fn team_scenario(runtime: &FleetRuntime) -> &env_sim::Scenario {
    runtime.team().scenario()
}

/// A small deterministic generator for the fleet-sim's noise and drops (splitmix64).
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

pub fn run_fleet_sim(args: FleetSimArgs) -> Result<()> {
    let file = FleetFile::load(&args.fleet)?;
    if !(0.0..1.0).contains(&args.drop) {
        bail!("--drop {}: a fraction in [0, 1)", args.drop);
    }
    let mut kills = Vec::new();
    for k in &args.kills {
        let (name, at) = k
            .split_once('@')
            .with_context(|| format!("--kill {k}: want NAME@SECONDS"))?;
        let at: f64 = at
            .parse()
            .with_context(|| format!("--kill {k}: want NAME@SECONDS"))?;
        let Some(i) = file.robots.iter().position(|r| r.name == name) else {
            bail!("--kill {k}: no robot `{name}` in {}", args.fleet.display());
        };
        kills.push((i, at));
    }
    let seed = args.seed.unwrap_or(match file.pois {
        fleet::PoiSource::Seed(s) => s,
        fleet::PoiSource::Listed(_) => 0,
    });
    // Start where the simulator starts this seed's agents.
    let scenario = &file.scenario;
    // The team the robots make (a bundle's is learned): as many of a species as its highest slot.
    let slot_index =
        |r: &fleet::Robot| -> usize { r.slot.rsplit('_').next().unwrap().parse().unwrap() };
    let count = |s: env_sim::Species| {
        file.robots
            .iter()
            .filter(|r| r.species == s)
            .map(|r| slot_index(r) + 1)
            .max()
            .unwrap_or(0)
    };
    let team = env_sim::TeamSpec::new(
        count(env_sim::Species::Rover),
        count(env_sim::Species::Drone),
        count(env_sim::Species::Comms),
    );
    let mut batch = env_sim::EnvBatch::new(scenario, vec![team])?;
    let mut out = batch.new_output();
    batch.reset(&[seed], &mut out)?;
    let mut robots: Vec<KinematicRobot> = file
        .robots
        .iter()
        .map(|r| {
            let i = slot_index(r);
            let a = batch.agents(r.species);
            let [x, y] = file.frame.to_map([a.x[i], a.y[i]]);
            KinematicRobot::new(r.base, Pose2 { x, y, yaw: 0.0 })
        })
        .collect();
    let mut wrong = vec![false; robots.len()];
    for name in &args.wrong_frame {
        let Some(k) = file.robots.iter().position(|r| &r.name == name) else {
            bail!(
                "--wrong-frame {name}: no robot `{name}` in {}",
                args.fleet.display()
            );
        };
        wrong[k] = true;
    }
    let mut simulated = vec![true; robots.len()];
    for name in &args.except {
        let Some(k) = file.robots.iter().position(|r| &r.name == name) else {
            bail!(
                "--except {name}: no robot `{name}` in {}",
                args.fleet.display()
            );
        };
        simulated[k] = false;
        let p = robots[k].pose;
        println!(
            "{}",
            serde_json::json!({"name": name, "x": p.x, "y": p.y, "yaw": p.yaw, "frame_id": file.frame.frame_id})
        );
    }
    let ctx = nodes::DdsSettings::from_env()?
        .in_enclave(Some(&args.enclave))?
        .context()?;
    let mut node = topics::new_node(&ctx, "/", "mcaa_fleet_sim")?;
    let mut odom = Vec::new();
    let mut cmd_subs = Vec::new();
    for (k, r) in file.robots.iter().enumerate() {
        // A robot driven elsewhere publishes its own odometry.
        odom.push(match (simulated[k], r.pose_source) {
            (false, _) => None,
            (true, PoseSource::Odometry) => Some(Ok(topics::publisher::<Odometry>(
                &mut node,
                &format!("/{}/odom", r.name),
            )?)),
            (true, PoseSource::Mocap) => Some(Err(topics::publisher::<PoseStamped>(
                &mut node,
                &format!("/{}/pose", r.name),
            )?)),
        });
        cmd_subs.push(match file.command {
            CmdKind::Twist => Err(topics::subscription::<Twist>(
                &mut node,
                &format!("/{}/cmd_vel", r.name),
            )?),
            CmdKind::TwistStamped => Ok(topics::subscription::<TwistStamped>(
                &mut node,
                &format!("/{}/cmd_vel", r.name),
            )?),
        });
    }
    let mut rng = Rng(args.noise_seed);
    // Heights (a drone's climb rate is the command's linear.z), and each robot's latest.
    let mut heights = vec![0.0f64; robots.len()];
    let mut climb = vec![0.0f64; robots.len()];
    let mut pending: Vec<VecDeque<(f64, Twist2, f64)>> = vec![VecDeque::new(); robots.len()];
    let noise_m = file.frame.length_to_map(args.pose_noise as f32);
    let dt = 0.005;
    let odom_every = (1.0 / args.odom_rate / dt).round().max(1.0) as u64;
    let t0 = Instant::now();
    let mut tick: u64 = 0;
    let n = robots.len();
    let min_sep = file.safety.min_separation;
    let drone: Vec<bool> = file
        .robots
        .iter()
        .map(|r| r.species == env_sim::Species::Drone)
        .collect();
    let mut apart = vec![false; n * n];
    let (mut closest, mut violations) = (f64::INFINITY, 0u64);
    // What reached the robots: commands taken (after drops) and the path the robots covered.
    let (mut commands, mut travelled) = (0u64, 0.0f64);
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    {
        let stop = stop.clone();
        let _ = ctrlc::set_handler(move || stop.store(true, std::sync::atomic::Ordering::SeqCst));
    }
    loop {
        let now = t0.elapsed().as_secs_f64();
        if now > args.duration || stop.load(std::sync::atomic::Ordering::SeqCst) {
            break;
        }
        for (k, sub) in cmd_subs.iter().enumerate() {
            loop {
                let t = match sub {
                    Err(s) => match s.take() {
                        Ok(Some((m, _))) => m,
                        _ => break,
                    },
                    Ok(s) => match s.take() {
                        Ok(Some((m, _))) => m.twist,
                        _ => break,
                    },
                };
                if args.drop > 0.0 && rng.uniform() < args.drop {
                    continue;
                }
                let c = Twist2 {
                    linear: [t.linear.x, t.linear.y],
                    angular: t.angular.z,
                };
                commands += 1;
                pending[k].push_back((now + args.latency, c, t.linear.z));
            }
        }
        let dead = |k: usize| !simulated[k] || kills.iter().any(|&(i, at)| i == k && now >= at);
        for (k, r) in robots.iter_mut().enumerate() {
            while pending[k].front().is_some_and(|(at, _, _)| *at <= now) {
                let (_, c, z) = pending[k].pop_front().unwrap();
                r.command = c;
                climb[k] = z;
            }
            if dead(k) {
                r.command = Twist2::ZERO;
                climb[k] = 0.0;
                continue;
            }
            let before = r.pose;
            r.advance(dt);
            travelled += (r.pose.x - before.x).hypot(r.pose.y - before.y);
            heights[k] = (heights[k] + climb[k] * dt).max(0.0);
        }
        // The truth, every tick: robots that stand (alive, simulated here), same level.
        for i in 0..n {
            if dead(i) {
                continue;
            }
            for j in i + 1..n {
                if dead(j) || drone[i] != drone[j] {
                    continue;
                }
                let (p, q) = (robots[i].pose, robots[j].pose);
                let d = (p.x - q.x).hypot(p.y - q.y);
                closest = closest.min(d);
                if d >= min_sep {
                    apart[i * n + j] = true;
                } else if apart[i * n + j] {
                    violations += 1;
                    apart[i * n + j] = false;
                }
            }
        }
        if tick % odom_every == 0 {
            let wall = stamp(wall_now());
            for (k, (r, p)) in robots.iter().zip(&odom).enumerate() {
                let Some(p) = p else { continue };
                if dead(k) || (args.drop > 0.0 && rng.uniform() < args.drop) {
                    continue;
                }
                let frame_id = if wrong[k] {
                    "odom".to_string()
                } else {
                    file.frame.frame_id.clone()
                };
                let header = Header {
                    stamp: wall,
                    frame_id,
                };
                let x = r.pose.x + noise_m * rng.normal();
                let y = r.pose.y + noise_m * rng.normal();
                let orientation = Quaternion::from_yaw(r.pose.yaw);
                match p {
                    Ok(p) => {
                        let mut m = Odometry {
                            header,
                            child_frame_id: format!("{}/base_link", file.robots[k].name),
                            ..Odometry::default()
                        };
                        m.pose.pose.position.x = x;
                        m.pose.pose.position.y = y;
                        m.pose.pose.position.z = heights[k];
                        m.pose.pose.orientation = orientation;
                        m.twist.twist = twist(&r.command);
                        let _ = topics::publish(p, m, Duration::from_millis(1));
                    }
                    Err(p) => {
                        let mut m = PoseStamped {
                            header,
                            ..PoseStamped::default()
                        };
                        m.pose.position.x = x;
                        m.pose.position.y = y;
                        m.pose.position.z = heights[k];
                        m.pose.orientation = orientation;
                        let _ = topics::publish(p, m, Duration::from_millis(1));
                    }
                }
            }
        }
        tick += 1;
        let sleep = (tick as f64) * dt - t0.elapsed().as_secs_f64();
        if sleep > 0.0 {
            std::thread::sleep(Duration::from_secs_f64(sleep));
        }
    }
    if let Some(p) = &args.truth {
        let json = serde_json::json!({
            "min_distance": closest,
            "separation_violations": violations,
            "min_separation": min_sep,
            "seconds": t0.elapsed().as_secs_f64(),
            "commands": commands,
            "travelled": travelled,
        });
        std::fs::write(p, json.to_string())
            .with_context(|| format!("cannot write {}", p.display()))?;
    }
    Ok(())
}
