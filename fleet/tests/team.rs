//! The fleet's team and control cycle against the simulator: given the poses `simulate` reaches
//! the team plays `simulate`'s episode bit for bit; kinematic robots driven through the whole
//! cycle (controller, safety filter, watchdog) in virtual time score close to it; lost robots
//! stop and rejoin; bad poses never move a robot.

use env_sim::scripted::{GreedyTeam, TeamPolicy};
use env_sim::{EnvBatch, PerSpecies, Scenario, Species, TeamSpec, agent_id};
use fleet::{
    FleetFile, FleetRuntime, FleetTeam, KinematicRobot, Pose2, PoseRefusal, Reading, Twist2,
};
use policies::TeamBundle;

/// A fleet file for the whole of `loose`'s team, POIs from `seed`.
fn fleet_text(frame: &str, seed: u64, extra: &str) -> String {
    let team = Scenario::load("loose").unwrap().team;
    let mut robots = String::new();
    for s in Species::ALL {
        for i in 0..team.count(s) {
            robots.push_str(&format!(
                "  - {{ name: r_{s}_{i}, slot: {} }}\n",
                agent_id(s, i)
            ));
        }
    }
    format!("scenario: loose\nframe: {frame}\nrobots:\n{robots}pois: {{ seed: {seed} }}\n{extra}")
}

fn positions(batch: &EnvBatch) -> PerSpecies<Vec<[f32; 2]>> {
    PerSpecies::from_fn(|s| {
        let a = batch.agents(s);
        a.x.iter().zip(&a.y).map(|(&x, &y)| [x, y]).collect()
    })
}

/// The fleet's readings of robots standing where `batch` has its agents.
fn readings(file: &FleetFile, batch: &EnvBatch) -> Vec<Reading> {
    let p = positions(batch);
    file.robots
        .iter()
        .map(|r| {
            let i: usize = r.slot.rsplit('_').next().unwrap().parse().unwrap();
            let [x, y] = file.frame.to_map(p[r.species][i]);
            Reading {
                pose: Some(Pose2 { x, y, yaw: 0.0 }),
                battery: None,
            }
        })
        .collect()
}

/// Plays one episode with `policy` in the simulator and, beside it, the fleet's team fed the
/// simulator's positions as poses: every state equal, and each goal where the simulator's agent
/// went next.
fn ideal_poses_replay(file: &FleetFile, mut team: FleetTeam, mut policy: Box<dyn TeamPolicy>) {
    let scenario = team.scenario().clone();
    let mut batch = EnvBatch::new(&scenario, vec![scenario.team]).unwrap();
    let mut out = batch.new_output();
    let mut actions = batch.new_actions();
    batch.reset(&[team.seed()], &mut out).unwrap();
    policy.reset(&batch);
    let mut goals = team.start(&readings(file, &batch)).unwrap();
    let json = |s: &env_sim::EnvState| serde_json::to_string(s).unwrap();
    assert_eq!(json(&team.state(0)), json(&batch.snapshot(0, 0)));
    while !batch.is_done() {
        policy.act(&batch, &out, &mut actions);
        batch.step(&actions, &mut out);
        let reached = readings(file, &batch);
        let still = team.state(0).agents;
        let now = batch.snapshot(0, 0).agents;
        for (k, (g, r)) in goals.iter().zip(&reached).enumerate() {
            let p = r.pose.unwrap();
            // An agent whose energy ran out on this step stayed where it was.
            let id = &file.robots[k].slot;
            let ran_out = now.iter().any(|a| &a.agent_id == id && !a.active)
                && still.iter().any(|a| &a.agent_id == id && a.active);
            if g.active && !g.settled && !ran_out {
                let d = (g.position[0] - p.x).hypot(g.position[1] - p.y);
                assert!(
                    d < 1e-5,
                    "robot {k}'s goal {:?} is not where it went {p:?} on step {}",
                    g.position,
                    batch.t()
                );
            }
        }
        goals = team.step(&reached);
        assert_eq!(
            json(&team.state(0)),
            json(&batch.snapshot(0, 0)),
            "state {}",
            batch.t()
        );
    }
    assert!(team.is_done());
    assert!(
        goals.iter().all(|g| !g.active),
        "no goals after the last step"
    );
}

#[test]
fn given_simulates_poses_the_team_plays_simulates_episode_bit_for_bit() {
    let frame = "{ origin: [1.5, -2.0], metres_per_unit: 0.1, yaw: 0.3 }";
    let file = FleetFile::from_yaml(&fleet_text(frame, 4242, ""), "t.yaml").unwrap();
    let scenario = file.scenario.clone();
    let bundle = TeamBundle::untrained(&scenario, scenario.team, 3);
    let team = FleetTeam::new(&file, &bundle, "untrained", None).unwrap();
    let policy = Box::new(
        bundle
            .controller(&EnvBatch::new(&scenario, vec![scenario.team]).unwrap())
            .unwrap(),
    );
    ideal_poses_replay(&file, team, policy);
    // A scripted team too, and another seed given on the side.
    let team = FleetTeam::scripted(
        &file,
        Box::new(GreedyTeam::new(&scenario)),
        "greedy",
        Some(77),
    )
    .unwrap();
    assert_eq!(team.seed(), 77);
    ideal_poses_replay(&file, team, Box::new(GreedyTeam::new(&scenario)));
}

/// Actions far out of range and not numbers: the simulator clamps them (a non-finite component
/// counts as 0), and so must the goals.
struct WildTeam(u32);

impl TeamPolicy for WildTeam {
    fn reset(&mut self, _: &EnvBatch) {}
    fn act(&mut self, _: &EnvBatch, _: &env_sim::StepOutput, actions: &mut PerSpecies<Vec<f32>>) {
        self.0 += 1;
        let wild = [
            7.5,
            -9.0,
            f32::NAN,
            0.3,
            f32::INFINITY,
            40.0,
            -0.2,
            0.1,
            -5.0,
        ];
        for s in Species::ALL {
            for (k, a) in actions[s].iter_mut().enumerate() {
                *a = wild[(k + self.0 as usize) % wild.len()];
            }
        }
    }
}

#[test]
fn wild_actions_make_the_goals_the_clamped_moves_the_simulator_makes() {
    let frame = "{ origin: [1.5, -2.0], metres_per_unit: 0.1, yaw: 0.3 }";
    let file = FleetFile::from_yaml(&fleet_text(frame, 99, ""), "t.yaml").unwrap();
    let team = FleetTeam::scripted(&file, Box::new(WildTeam(0)), "wild", None).unwrap();
    ideal_poses_replay(&file, team, Box::new(WildTeam(0)));
}

#[test]
fn a_bundle_whose_slots_are_not_the_fleets_is_refused_with_both_lists() {
    let file =
        FleetFile::from_yaml(&fleet_text("{ metres_per_unit: 0.1 }", 1, ""), "t.yaml").unwrap();
    let scenario = file.scenario.clone();
    let small = TeamBundle::untrained(&scenario, TeamSpec::new(9, 6, 4), 3);
    let e = FleetTeam::new(&file, &small, "small.safetensors", None)
        .err()
        .unwrap();
    assert_eq!(
        e.to_string(),
        "fleet team: the fleet does not match bundle `small.safetensors`: slots without a robot [], robots' slots the bundle lacks [rover_9]"
    );
}

/// A fleet of kinematic robots, driven through the control cycle in virtual time.
struct VirtualFleet {
    runtime: FleetRuntime,
    robots: Vec<KinematicRobot>,
    now: f64,
    dt: f64,
    commands: Vec<Twist2>,
    /// Control periods between a command sent and its effect (latency), and the commands on
    /// their way.
    lag: usize,
    on_the_way: std::collections::VecDeque<Vec<Twist2>>,
    /// Standard deviation of the noise on each pose's x and y, metres, and its generator.
    noise: f64,
    /// The fraction of commands lost on their way (the robot keeps the one before).
    drop: f64,
    rng: u64,
    /// The truth, on the robots' real positions (as `mcaa fleet-sim --truth` keeps it): drones
    /// against drones, ground robots against ground ones.
    drone: Vec<bool>,
    separation: f64,
    apart: Vec<bool>,
    true_violations: u64,
}

impl VirtualFleet {
    fn new(file: &FleetFile, team: FleetTeam) -> VirtualFleet {
        // The robots stand where the simulator starts the episode.
        let scenario = team.scenario().clone();
        let spec = team.played().0.team(0);
        let mut batch = EnvBatch::new(&scenario, vec![spec]).unwrap();
        let mut out = batch.new_output();
        batch.reset(&[team.seed()], &mut out).unwrap();
        let robots = readings(file, &batch)
            .iter()
            .zip(&file.robots)
            .map(|(r, robot)| KinematicRobot::new(robot.base, r.pose.unwrap()))
            .collect();
        VirtualFleet {
            runtime: FleetRuntime::new(file, team),
            robots,
            now: 0.0,
            dt: 1.0 / file.control_rate,
            commands: Vec::new(),
            lag: 0,
            on_the_way: Default::default(),
            noise: 0.0,
            drop: 0.0,
            rng: 0x9E37_79B9_7F4A_7C15,
            drone: file
                .robots
                .iter()
                .map(|r| r.species == Species::Drone)
                .collect(),
            separation: file.safety.min_separation,
            apart: vec![false; file.robots.len().pow(2)],
            true_violations: 0,
        }
    }

    /// A uniform draw in (0, 1) (xorshift).
    fn uniform(&mut self) -> f64 {
        self.rng ^= self.rng << 13;
        self.rng ^= self.rng >> 7;
        self.rng ^= self.rng << 17;
        ((self.rng >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// A standard normal draw (Box-Muller).
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }

    fn watch_truth(&mut self) {
        let n = self.robots.len();
        for i in 0..n {
            for j in i + 1..n {
                if self.drone[i] != self.drone[j] {
                    continue;
                }
                let (p, q) = (self.robots[i].pose, self.robots[j].pose);
                let d = (p.x - q.x).hypot(p.y - q.y);
                if d >= self.separation {
                    self.apart[i * n + j] = true;
                } else if self.apart[i * n + j] {
                    self.true_violations += 1;
                    self.apart[i * n + j] = false;
                }
            }
        }
    }

    /// One control period: poses of the robots `seen` in, commands out, the robots moved.
    fn period(&mut self, seen: impl Fn(usize) -> bool) {
        for k in 0..self.robots.len() {
            if seen(k) {
                let mut pose = self.robots[k].pose;
                if self.noise > 0.0 {
                    pose.x += self.noise * self.normal();
                    pose.y += self.noise * self.normal();
                    // Noise beyond what the file states may read as a jump: refused, logged.
                    let _ = self.runtime.pose(k, pose, self.now);
                } else {
                    self.runtime.pose(k, pose, self.now).unwrap();
                }
            }
        }
        self.runtime.tick(self.now, &mut self.commands).unwrap();
        self.on_the_way.push_back(self.commands.clone());
        if self.on_the_way.len() > self.lag {
            let arrived = self.on_the_way.pop_front().unwrap();
            for (k, c) in arrived.iter().enumerate() {
                if self.drop == 0.0 || self.uniform() >= self.drop {
                    self.robots[k].command = *c;
                }
            }
        }
        for r in self.robots.iter_mut() {
            r.advance(self.dt);
        }
        self.watch_truth();
        self.now += self.dt;
    }
}

const LAB: &str = "
step_period: 1.0
control_rate: 20
limits:
  unicycle: { linear: 3.0, angular: 8.0, linear_accel: 8.0, angular_accel: 40.0 }
  holonomic: { linear: 3.0, linear_accel: 8.0 }
safety: { min_separation: 0.1, pose_timeout: 0.3 }
";

/// greedy (the scenario's team) on the fleet of `file`.
fn greedy_team(file: &FleetFile) -> FleetTeam {
    FleetTeam::scripted(
        file,
        Box::new(GreedyTeam::new(&file.scenario)),
        "greedy",
        None,
    )
    .unwrap()
}

/// The team fitness of greedy's episode `seed` in the simulator.
fn greedy_in_simulate(scenario: &Scenario, seed: u64) -> f64 {
    let mut batch = EnvBatch::new(scenario, vec![scenario.team]).unwrap();
    let mut out = batch.new_output();
    let mut actions = batch.new_actions();
    batch.reset(&[seed], &mut out).unwrap();
    let mut greedy = GreedyTeam::new(scenario);
    greedy.reset(&batch);
    while !batch.is_done() {
        greedy.act(&batch, &out, &mut actions);
        batch.step(&actions, &mut out);
    }
    batch.snapshot(0, 0).team_fitness
}

/// greedy on loose at 0.5 m a unit (a 25 m field, a 5 m start square), rovers and stations on
/// unicycle bases, drones holonomic, `separation` metres apart, commands acting `lag` control
/// periods after they are sent and the fleet file saying `command_latency`: the fleet's and the
/// simulator's team fitness summed over seeds 11 to 20, and the separation violations.
fn virtual_runs(lag: usize, command_latency: f64, separation: f64) -> (f64, f64, u64) {
    let frame = "{ origin: [0.0, 0.0], metres_per_unit: 0.5 }";
    let lab = LAB.replace(
        "min_separation: 0.1, pose_timeout: 0.3 }",
        &format!(
            "min_separation: {separation}, pose_timeout: 0.3, command_latency: {command_latency} }}"
        ),
    );
    let (mut fleet_sum, mut sim_sum, mut violations) = (0.0, 0.0, 0);
    for seed in 11u64..=20 {
        let file = FleetFile::from_yaml(&fleet_text(frame, seed, &lab), "lab.yaml").unwrap();
        assert_eq!(file.safety.command_latency, command_latency);
        assert_eq!(file.safety.min_separation, separation);
        let scenario = file.scenario.clone();
        let team = greedy_team(&file);
        let mut fleet = VirtualFleet::new(&file, team);
        fleet.lag = lag;
        while !fleet.runtime.is_done() {
            fleet.period(|_| true);
            assert!(
                fleet.now < 70.0,
                "the episode of 60 steps ends in about 60 s"
            );
        }
        let got = fleet.runtime.team().state(0).team_fitness;
        let want = greedy_in_simulate(&scenario, seed);
        let log = &fleet.runtime.log;
        eprintln!("lag {lag}, seed {seed}: fleet {got:.1}, simulate {want:.1}, {log:?}");
        assert_eq!(log.watchdog_halts, 0);
        fleet_sum += got;
        sim_sum += want;
        violations += log.separation_violations;
    }
    (fleet_sum, sim_sum, violations)
}

#[test]
fn kinematic_robots_in_virtual_time_score_close_to_the_simulator() {
    // The fleet's scores sum to within 10 % of the simulator's on the same seeds (greedy is
    // chaotic: a seed alone moves more), and no pair of robots that was apart came closer than
    // the separation: 0.1 m (0.2 units) apart.
    let (fleet, sim, violations) = virtual_runs(0, 0.0, 0.1);
    eprintln!(
        "separation 0.1 m: fleet {fleet:.0}, simulate {sim:.0}, {:.3}",
        fleet / sim
    );
    assert!(
        (fleet - sim).abs() <= 0.1 * sim,
        "fleet {fleet}, simulate {sim}"
    );
    assert_eq!(violations, 0);
    // 0.3 m (0.6 units; the simulator lets agents share a point): still safe and within 10 %,
    // robots blocked head on steered round each other (they locked in place, 0.75 of the
    // simulator, when the filter turned them from their goals only as fast as the controller
    // turned them back).
    let (fleet, sim, violations) = virtual_runs(0, 0.0, 0.3);
    eprintln!(
        "separation 0.3 m: fleet {fleet:.0}, simulate {sim:.0}, {:.3}",
        fleet / sim
    );
    assert!(
        (fleet - sim).abs() <= 0.1 * sim,
        "fleet {fleet}, simulate {sim}"
    );
    assert_eq!(violations, 0);
}

#[test]
fn a_latency_the_fleet_file_states_is_looked_ahead_by_and_costs_little() {
    // Commands acting 200 ms late. Told so, the controller and the filter reckon each robot
    // forward through the commands in flight: still within 10 %, no violation. Not told, the
    // same robots overshoot and close on each other.
    let (fleet, sim, violations) = virtual_runs(4, 0.2, 0.1);
    assert!(
        (fleet - sim).abs() <= 0.1 * sim,
        "fleet {fleet}, simulate {sim}"
    );
    assert_eq!(violations, 0);
    let (blind, _, blind_violations) = virtual_runs(4, 0.0, 0.1);
    assert!(
        blind < 0.8 * sim,
        "unaware of the latency: {blind} against {sim}"
    );
    assert!(blind_violations > 0);
}

/// greedy on the whole of loose's team at 0.25 m a unit, episode seed `seed`, in virtual time.
fn greedy_lab(seed: u64) -> VirtualFleet {
    let file = FleetFile::from_yaml(
        &fleet_text("{ metres_per_unit: 0.25 }", seed, LAB),
        "lab.yaml",
    )
    .unwrap();
    let team = greedy_team(&file);
    VirtualFleet::new(&file, team)
}

#[test]
fn the_watchdog_halts_a_robot_within_two_control_periods_of_its_lost_pose_and_it_rejoins() {
    let mut fleet = greedy_lab(5);
    // Three seconds of play, so rover 0 is moving.
    for _ in 0..60 {
        fleet.period(|_| true);
    }
    assert_ne!(fleet.commands[0], Twist2::ZERO, "rover 0 drives");
    // Its pose stops coming: timeout 0.3 s is 6 periods; the halt comes at the first tick past
    // it, so within 2 periods of the pose going stale.
    let lost_at = fleet.now;
    let mut halted_at = None;
    for _ in 0..20 {
        fleet.period(|k| k != 0);
        if halted_at.is_none() && fleet.commands[0] == Twist2::ZERO {
            halted_at = Some(fleet.now - fleet.dt);
        }
    }
    let halted_at = halted_at.expect("halted");
    let stale_at = lost_at - fleet.dt + 0.3;
    assert!(
        halted_at > stale_at - 1e-9 && halted_at <= stale_at + 2.0 * fleet.dt + 1e-9,
        "stale at {stale_at:.3} s, halted at {halted_at:.3} s"
    );
    // The team counts it inactive at the next policy step, and the others still play.
    for _ in 0..20 {
        fleet.period(|k| k != 0);
    }
    let state = fleet.runtime.team().state(0);
    assert!(!state.agents[0].active, "lost rover 0 is inactive");
    assert!(state.agents[1].active);
    assert!(fleet.runtime.log.watchdog_halts > 0);
    // Its pose returns: it rejoins at the next step and drives again.
    for _ in 0..40 {
        fleet.period(|_| true);
    }
    assert!(
        fleet.runtime.team().state(0).agents[0].active,
        "rover 0 rejoined"
    );
    assert!(fleet.commands.iter().any(|c| *c != Twist2::ZERO));
}

#[test]
fn bad_poses_are_refused_and_the_emergency_stop_halts_everyone() {
    let mut fleet = greedy_lab(5);
    for _ in 0..40 {
        fleet.period(|_| true);
    }
    let good = fleet.runtime.last_pose(0).unwrap();
    let now = fleet.now;
    let nan = Pose2 {
        x: f64::NAN,
        ..good
    };
    assert_eq!(fleet.runtime.pose(0, nan, now), Err(PoseRefusal::NotFinite));
    // 3 m in 50 ms from a robot limited to 2 m/s: a jump.
    // Its last pose came one period before `now`.
    let jump = Pose2 {
        x: good.x + 3.0,
        ..good
    };
    match fleet.runtime.pose(0, jump, now) {
        Err(PoseRefusal::Jump { metres, seconds }) => {
            assert!((metres - 3.0).abs() < 1e-9 && (seconds - fleet.dt).abs() < 1e-9)
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(
        fleet.runtime.last_pose(0),
        Some(good),
        "the refused poses were not taken"
    );
    assert_eq!(fleet.runtime.log.poses_refused, 2);
    fleet.runtime.set_estop(true);
    fleet.period(|_| true);
    assert!(
        fleet.commands.iter().all(|c| *c == Twist2::ZERO),
        "{:?}",
        fleet.commands
    );
    fleet.runtime.set_estop(false);
    fleet.period(|_| true);
    assert!(fleet.commands.iter().any(|c| *c != Twist2::ZERO));
}

#[test]
fn a_robots_battery_is_the_energy_its_policy_reads() {
    let file =
        FleetFile::from_yaml(&fleet_text("{ metres_per_unit: 0.1 }", 8, ""), "t.yaml").unwrap();
    let scenario = file.scenario.clone();
    let mut team = greedy_team(&file);
    let batch = {
        let mut b = EnvBatch::new(&scenario, vec![scenario.team]).unwrap();
        let mut out = b.new_output();
        b.reset(&[8], &mut out).unwrap();
        b
    };
    let mut r = readings(&file, &batch);
    r[0].battery = Some(0.25);
    team.start(&r).unwrap();
    let state = team.state(0);
    assert_eq!(state.agents[0].energy, 0.25, "rover_0 reads its battery");
    assert_eq!(
        state.agents[1].energy, 1.0,
        "rover_1 has none: the start energy"
    );
    // Its observation's energy is the battery's (rovers' energy fraction is one of its inputs).
    let (b, out, _) = team.played();
    let dim = b.obs_dim(Species::Rover);
    assert_eq!(
        state.observe(team.scenario(), 0).unwrap(),
        out.obs[Species::Rover][..dim]
    );
}

#[test]
fn a_drones_height_setpoint_is_tracked_by_its_climb_rate() {
    // Drones start on the ground; fed their heights, they climb to the heights their policy
    // asks (goal.height) within a step, and ground robots get no climb rate.
    let mut fleet = greedy_lab(6);
    let mut z = vec![0.0f64; fleet.robots.len()];
    for _ in 0..100 {
        for (k, h) in z.iter().enumerate() {
            fleet.runtime.height(k, *h);
        }
        fleet.period(|_| true);
        for (k, h) in z.iter_mut().enumerate() {
            *h += fleet.runtime.vertical(k) * fleet.dt;
        }
    }
    let state = fleet.runtime.team().state(0);
    let mut checked = 0;
    // The robots are in the state's agent order (fleet_text lists them so).
    for k in 0..fleet.robots.len() {
        let g = fleet.runtime.goals()[k];
        if state.agents[k].species == Species::Drone {
            if g.active {
                assert!(g.height > 0.0);
                assert!(
                    (z[k] - g.height).abs() < 0.05,
                    "drone {k} at {} for {}",
                    z[k],
                    g.height
                );
                checked += 1;
            }
        } else {
            assert_eq!(fleet.runtime.vertical(k), 0.0);
        }
    }
    assert_eq!(checked, 6, "loose's six drones");
}

/// greedy at 0.3 m apart with every pose off by Gaussian noise of `noise` metres a coordinate,
/// the fleet file saying `pose_uncertainty`: (fleet's summed fitness, simulate's, true
/// violations) over seeds 11 to 20.
fn noisy_runs(noise: f64, uncertainty: f64, drop: f64) -> (f64, f64, u64) {
    let frame = "{ origin: [0.0, 0.0], metres_per_unit: 0.5 }";
    let lab = LAB.replace(
        "min_separation: 0.1, pose_timeout: 0.3 }",
        &format!("min_separation: 0.3, pose_timeout: 0.3, pose_uncertainty: {uncertainty} }}"),
    );
    let (mut fleet_sum, mut sim_sum, mut violations) = (0.0, 0.0, 0);
    for seed in 11u64..=20 {
        let file = FleetFile::from_yaml(&fleet_text(frame, seed, &lab), "lab.yaml").unwrap();
        let scenario = file.scenario.clone();
        let team = greedy_team(&file);
        let mut fleet = VirtualFleet::new(&file, team);
        fleet.noise = noise;
        fleet.drop = drop;
        fleet.rng ^= seed;
        while !fleet.runtime.is_done() && fleet.now < 70.0 {
            fleet.period(|_| true);
        }
        fleet_sum += fleet.runtime.team().state(0).team_fitness;
        sim_sum += greedy_in_simulate(&scenario, seed);
        eprintln!(
            "noise {noise} seed {seed}: true violations {}",
            fleet.true_violations
        );
        violations += fleet.true_violations;
    }
    (fleet_sum, sim_sum, violations)
}

#[test]
fn noisy_poses_and_lost_commands_keep_the_separation_when_the_file_states_the_uncertainty() {
    // Every pose 0.25 m off a coordinate (0.5 units, fleet-sim's `--pose-noise 0.5` on the
    // field), 0.3 m kept. The file stating three standard deviations (0.75 m), the filter's
    // margins hold on the true positions; not told, the same robots touch.
    let (fleet, sim, violations) = noisy_runs(0.25, 0.75, 0.0);
    eprintln!("noise 0.25 m, told: {fleet:.0} of {sim:.0}, {violations} true violations");
    assert_eq!(violations, 0);
    assert!(fleet > 0.3 * sim, "fleet {fleet}, simulate {sim}");
    let (_, _, blind) = noisy_runs(0.25, 0.0, 0.0);
    assert!(
        blind > 0,
        "noise the file does not state breaks the separation"
    );
    // 10 % and 30 % of commands lost (the robot keeps the one before): no violation.
    for drop in [0.1, 0.3] {
        let (fleet, sim, violations) = noisy_runs(0.0, 0.0, drop);
        eprintln!("drop {drop}: {fleet:.0} of {sim:.0}, {violations} true violations");
        assert_eq!(violations, 0, "drop {drop}");
        assert!(
            fleet > 0.65 * sim,
            "drop {drop}: fleet {fleet}, simulate {sim}"
        );
    }
}

/// With `pose_uncertainty: 0.3` (a measurement's standard deviation 0.1 m), a robot's position
/// is filtered: hand-computed Kalman updates of a standing robot, a measurement far off the
/// prediction restarting the filter from it, and the team starting only once every robot's
/// filter has taken [`fleet::SETTLE`] measurements.
#[test]
fn noisy_poses_are_filtered_by_hand_computed_kalman_updates_and_the_team_waits_for_them() {
    let lab = LAB.replace(
        "min_separation: 0.1, pose_timeout: 0.3 }",
        "min_separation: 0.1, pose_timeout: 0.3, pose_uncertainty: 0.3 }",
    );
    let file = FleetFile::from_yaml(
        &fleet_text("{ metres_per_unit: 0.25 }", 5, &lab),
        "lab.yaml",
    )
    .unwrap();
    let team = greedy_team(&file);
    let mut rt = FleetRuntime::new(&file, team);
    let at = |x: f64| Pose2 {
        x,
        y: 1.0,
        yaw: 0.0,
    };
    rt.pose(0, at(1.0), 0.0).unwrap();
    assert_eq!(
        rt.last_pose(0).unwrap().x,
        1.0,
        "the first measurement as it is"
    );
    // Nothing sent yet: the prediction is the estimate. Prior 0.01 + 0.05^2 x 0.05 = 0.010125,
    // gain 0.010125 / 0.020125.
    rt.pose(0, at(1.2), 0.05).unwrap();
    let gain = 0.010125 / 0.020125;
    let x = rt.last_pose(0).unwrap().x;
    assert!((x - (1.0 + gain * 0.2)).abs() < 1e-12, "{x}");
    // Variance (1 - gain) x 0.010125 = 0.0050311; at 0.25 s the prior is 0.0055311 and 1.9 m
    // off is 15 standard deviations of (prior + noise): the filter starts again from it.
    rt.pose(0, at(3.1), 0.25).unwrap();
    assert_eq!(rt.last_pose(0).unwrap().x, 3.1);
    // The team waits for every robot's filter to settle.
    let n = file.robots.len();
    let mut commands = Vec::new();
    for m in 0..fleet::SETTLE {
        let t = 1.0 + 0.05 * f64::from(m);
        for k in 0..n {
            rt.pose(k, at(k as f64), t).unwrap();
        }
        rt.tick(t, &mut commands).unwrap();
        assert_eq!(
            rt.started(),
            m + 1 == fleet::SETTLE,
            "after {} measurements",
            m + 1
        );
    }
}

/// A measurement, not a test (docs/FLEET.md, the virtual-time table of the pose filter): a
/// bundle on a fleet file with noisy poses in virtual time, the truth on the real positions.
/// `MCAA_BUNDLE=team.safetensors MCAA_FLEET=fleet.yaml [MCAA_NOISE=0.25] [MCAA_U=0.75] cargo test
/// --release -p fleet --test team bundle_on_noisy_poses -- --ignored --nocapture`
#[test]
#[ignore]
fn bundle_on_noisy_poses() {
    let var = |k: &str| std::env::var(k).unwrap_or_else(|_| panic!("set {k}"));
    let bundle = TeamBundle::load(var("MCAA_BUNDLE").as_ref()).unwrap();
    let text = std::fs::read_to_string(var("MCAA_FLEET")).unwrap();
    let noise: f64 = std::env::var("MCAA_NOISE").map_or(0.25, |v| v.parse().unwrap());
    let u: f64 = std::env::var("MCAA_U").map_or(0.75, |v| v.parse().unwrap());
    let text = text.replace(
        "pose_timeout: 0.3 }",
        &format!("pose_timeout: 0.3, command_latency: 0.005, pose_uncertainty: {u} }}"),
    );
    let (mut violations, mut fitness) = (0, 0.0);
    for seed in 7_000_000u64..7_000_010 {
        let file = FleetFile::from_yaml(&text, "fleet.yaml").unwrap();
        let team = FleetTeam::new(&file, &bundle, "bundle", Some(seed)).unwrap();
        let mut fleet = VirtualFleet::new(&file, team);
        fleet.noise = noise;
        fleet.rng ^= seed;
        while !fleet.runtime.is_done() && fleet.now < 70.0 {
            fleet.period(|_| true);
        }
        let f = fleet.runtime.team().state(0).team_fitness;
        eprintln!(
            "seed {seed}: {} true violations, fitness {f:.1}",
            fleet.true_violations
        );
        violations += fleet.true_violations;
        fitness += f;
    }
    eprintln!(
        "noise {noise} m, stated {u} m: {violations} true violations, fitness {:.1}",
        fitness / 10.0
    );
}

/// Each species' policy steps ending more than half a unit from where the step sent the robot,
/// over greedy's episodes on seeds 11 to 20 at `separation` metres apart, and the fleet's team
/// fitness over the simulator's.
fn missed_goals(separation: f64) -> ([f64; 3], f64) {
    let frame = "{ origin: [0.0, 0.0], metres_per_unit: 0.5 }";
    let lab = LAB.replace(
        "min_separation: 0.1, pose_timeout: 0.3 }",
        &format!("min_separation: {separation}, pose_timeout: 0.3 }}"),
    );
    let (mut missed, mut steps) = ([0usize; 3], [0usize; 3]);
    let (mut fleet_sum, mut sim_sum) = (0.0, 0.0);
    for seed in 11u64..=20 {
        let file = FleetFile::from_yaml(&fleet_text(frame, seed, &lab), "lab.yaml").unwrap();
        let scenario = file.scenario.clone();
        let team = greedy_team(&file);
        let mut fleet = VirtualFleet::new(&file, team);
        let mut t = fleet.runtime.team().t();
        let mut goals = fleet.runtime.goals().to_vec();
        while !fleet.runtime.is_done() {
            fleet.period(|_| true);
            if fleet.runtime.team().t() != t {
                for (k, g) in goals.iter().enumerate().filter(|(_, g)| g.active) {
                    let p = fleet.robots[k].pose;
                    let units = (p.x - g.position[0]).hypot(p.y - g.position[1]) / 0.5;
                    let s = file.robots[k].species.index();
                    steps[s] += 1;
                    missed[s] += (units > 0.5) as usize;
                }
                t = fleet.runtime.team().t();
            }
            goals = fleet.runtime.goals().to_vec();
        }
        fleet_sum += fleet.runtime.team().state(0).team_fitness;
        sim_sum += greedy_in_simulate(&scenario, seed);
    }
    (
        std::array::from_fn(|s| missed[s] as f64 / steps[s].max(1) as f64),
        fleet_sum / sim_sum,
    )
}

#[test]
fn robots_kept_apart_still_end_their_moves_where_the_policy_sent_them() {
    // 0.3 m apart, greedy's rovers head for the same places: blocked head on, each is steered
    // along the margin and round the other. When the filter only turned them from their goals
    // as fast as their controllers turned them back, 23 % of the rovers' steps ended more than
    // half a unit short, most with the pair facing each other at the margin.
    let (missed, ratio) = missed_goals(0.3);
    eprintln!(
        "missed: rovers {:.3}, drones {:.3}, comms {:.3}; fleet / simulate {ratio:.3}",
        missed[0], missed[1], missed[2]
    );
    assert!(missed[0] < 0.15, "rovers {missed:?}");
    assert!(missed[1] < 0.05 && missed[2] < 0.05, "{missed:?}");
}

/// greedy's episode on the fleet's team, beside the simulator's batch of the same scenario
/// (the file's, with its slots held back for detections) fed the same POIs by
/// [`EnvBatch::place_poi`]: `reports` (state, map metres) go to the team before it acts on that
/// state (state 0: before it starts). Every state must be equal; returns what each report did
/// and the team's states.
fn detections_replay(
    file: &FleetFile,
    reports: &[(u32, [f64; 2])],
) -> (
    Vec<Result<fleet::Detection, fleet::DetectionRefusal>>,
    Vec<env_sim::EnvState>,
) {
    let mut team = greedy_team(file);
    let scenario = team.scenario().clone();
    let d = file.detections.as_ref().unwrap();
    let first = scenario.pois.iter().map(|g| g.count).sum::<usize>() - d.capacity;
    let mut batch = EnvBatch::new(&scenario, vec![scenario.team]).unwrap();
    for k in first..first + d.capacity {
        batch.place_poi(0, k, [0.0, 0.0], 0.0);
    }
    let mut out = batch.new_output();
    let mut actions = batch.new_actions();
    let mut policy = GreedyTeam::new(&file.scenario);
    let (mut outcomes, mut states) = (Vec::new(), Vec::new());
    let mut report = |team: &mut FleetTeam, batch: &mut EnvBatch, t: u32| {
        for &(_, p) in reports.iter().filter(|(at, _)| *at == t) {
            let got = team.detect(p);
            if let Ok(fleet::Detection::Placed { poi }) = got {
                batch.place_poi(0, poi, file.frame.to_world(p), d.value);
            }
            outcomes.push(got);
        }
    };
    // Where the robots stand: the simulator's start (a reset before the placements, to read it).
    batch.reset(&[team.seed()], &mut out).unwrap();
    let start = readings(file, &batch);
    report(&mut team, &mut batch, 0);
    batch.reset(&[team.seed()], &mut out).unwrap();
    policy.reset(&batch);
    team.start(&start).unwrap();
    let json = |s: &env_sim::EnvState| serde_json::to_string(s).unwrap();
    assert_eq!(json(&team.state(0)), json(&batch.snapshot(0, 0)));
    states.push(team.state(0));
    while !batch.is_done() {
        let t = batch.t();
        if t > 0 {
            report(&mut team, &mut batch, t);
        }
        policy.act(&batch, &out, &mut actions);
        batch.step(&actions, &mut out);
        team.step(&readings(file, &batch));
        assert_eq!(
            json(&team.state(0)),
            json(&batch.snapshot(0, 0)),
            "state {}",
            batch.t()
        );
        states.push(team.state(0));
    }
    (outcomes, states)
}

#[test]
fn a_detectors_pois_join_the_episode_as_the_simulators_own_and_the_rest_is_refused() {
    use fleet::{Detection, DetectionRefusal};
    // Loose on a 25 m field, three slots held back for vanilla POIs worth 10, reports within
    // 0.2 m of a known POI merged into it.
    let frame = "{ origin: [0.0, 0.0], metres_per_unit: 0.5 }";
    let extra =
        "detections: { capacity: 3, value: 10.0, kind: vanilla, coupling: 1, merge_within: 0.2 }\n";
    let file = FleetFile::from_yaml(&fleet_text(frame, 4242, extra), "t.yaml").unwrap();
    let plain = FleetFile::from_yaml(&fleet_text(frame, 4242, ""), "t.yaml").unwrap();
    // Held back and never reported, the slots change nothing: greedy plays the episode of the
    // file without them, its 24 POIs and every agent equal on every state.
    let (_, held) = detections_replay(&file, &[]);
    let mut team = greedy_team(&plain);
    let mut batch = EnvBatch::new(&plain.scenario, vec![plain.scenario.team]).unwrap();
    let mut out = batch.new_output();
    batch.reset(&[team.seed()], &mut out).unwrap();
    team.start(&readings(&plain, &batch)).unwrap();
    let mut policy = GreedyTeam::new(&plain.scenario);
    policy.reset(&batch);
    let mut actions = batch.new_actions();
    for state in &held {
        let mine = team.state(0);
        assert_eq!(state.pois.len(), 27);
        assert_eq!(&state.pois[..24], &mine.pois[..], "state {}", state.step);
        assert_eq!(state.agents, mine.agents, "state {}", state.step);
        assert!(
            state.pois[24..]
                .iter()
                .all(|p| p.value == 0.0 && p.best_score == 0.0)
        );
        if batch.is_done() {
            break;
        }
        policy.act(&batch, &out, &mut actions);
        batch.step(&actions, &mut out);
        team.step(&readings(&plain, &batch));
    }
    // Reported: one before the start, at 5 m, 5 m (world (10, 10)), seen again 0.1 m off;
    // two on state 10, a fourth refused (full), one outside, one not a number, and one at a
    // POI of the scenario's own (merged into it).
    let own = file.frame.to_map([held[0].pois[3].x, held[0].pois[3].y]);
    let reports = [
        (0, [5.0, 5.0]),
        (0, [5.1, 5.0]),
        (10, [12.0, 7.5]),
        (10, [20.0, 20.0]),
        (10, [3.0, 3.0]),
        (10, [30.0, 5.0]),
        (10, [f64::NAN, 5.0]),
        (10, [own[0] + 0.05, own[1]]),
    ];
    let (outcomes, states) = detections_replay(&file, &reports);
    assert_eq!(
        outcomes,
        vec![
            Ok(Detection::Placed { poi: 24 }),
            Ok(Detection::Known { poi: 24 }),
            Ok(Detection::Placed { poi: 25 }),
            Ok(Detection::Placed { poi: 26 }),
            Err(DetectionRefusal::Full { capacity: 3 }),
            Err(DetectionRefusal::Outside {
                position: [30.0, 5.0]
            }),
            Err(DetectionRefusal::NotFinite),
            Ok(Detection::Known { poi: 3 }),
        ]
    );
    // The first is a POI from state 0 on, at world (10, 10); the next two from state 11, the
    // step after their reports, at (24, 15) and (40, 40), worth 10.
    let p = &states[0].pois[24];
    assert_eq!(
        (p.x, p.y, p.value, p.timed, p.low_power),
        (10.0, 10.0, 10.0, false, false)
    );
    for (k, at) in [(25, [24.0, 15.0]), (26, [40.0, 40.0])] {
        assert_eq!(
            states[10].pois[k].value, 0.0,
            "POI {k} before its report's step"
        );
        let p = &states[11].pois[k];
        assert_eq!(([p.x, p.y], p.value), (at, 10.0), "POI {k}");
    }
    // The team fitness counts them as any POI.
    let last = states.last().unwrap();
    let sum: f64 = last.pois.iter().map(|p| p.best_score as f64).sum();
    assert_eq!(last.team_fitness, sum);
    // greedy's rovers sense each one and take it whole.
    let best: Vec<f32> = last.pois[24..].iter().map(|p| p.best_score).collect();
    assert_eq!(best, [10.0; 3]);
    // A fleet file without detections refuses every report.
    let mut none = greedy_team(&plain);
    assert_eq!(none.detect([5.0, 5.0]), Err(DetectionRefusal::NotExpected));
}
