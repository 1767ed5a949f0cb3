//! One control cycle of a fleet, without I/O: poses in as they arrive, a velocity command per
//! robot out at each tick of the control rate. `mcaa fleet` feeds it from DDS in wall time;
//! tests feed it kinematic robots in virtual time; both run this code.
//!
//! A tick does, in order:
//! 1. the policy step when one is due (every `step_period` from the first tick at which every
//!    robot has a fresh pose): the team's new goals;
//! 2. each robot's command from its controller, or a halt: no fresh pose (the watchdog), the
//!    policy step overdue by more than a step, the emergency stop, the robot not playing;
//! 3. the safety filter over the whole fleet.
//!
//! Bad poses are refused one by one and never reach the team: not finite, or a jump no robot
//! could make (more than twice its speed limit allows since its last pose, plus
//! [`JUMP_SLACK`] and twice the fleet file's `pose_uncertainty`).

use crate::control::{Pose2, Twist2, WaypointController};
use crate::file::FleetFile;
use crate::safety::{Body, SafetyFilter};
use crate::team::{Detection, DetectionRefusal, FleetTeam, Goal, Reading};

/// Metres a pose may move beyond what the robot's speed allows before it is refused as a jump.
pub const JUMP_SLACK: f64 = 0.25;

/// Why a pose was not taken.
#[derive(Clone, Debug, PartialEq)]
pub enum PoseRefusal {
    NotFinite,
    /// It moved `metres` in `seconds`, more than the robot can.
    Jump {
        metres: f64,
        seconds: f64,
    },
}

impl std::fmt::Display for PoseRefusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PoseRefusal::NotFinite => write!(f, "a pose that is not finite"),
            PoseRefusal::Jump { metres, seconds } => {
                write!(
                    f,
                    "a jump of {metres:.3} m in {seconds:.3} s, more than the robot can move"
                )
            }
        }
    }
}

/// What a run's safety looked like.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SafetyLog {
    /// The smallest distance between two robots' last poses seen at any tick, metres.
    pub min_distance: f64,
    /// Times a pair that was at least `min_separation` apart came closer than that.
    pub separation_violations: u64,
    /// Robot-ticks halted by the watchdog (no fresh pose, or the policy overdue).
    pub watchdog_halts: u64,
    /// Poses refused (not finite, jumps).
    pub poses_refused: u64,
}

/// The motion dead reckoning may get wrong, as a fraction of what it predicts (slip, the
/// acceleration limits, a lost command): the pose filter's process noise.
pub const RECKONING_ERROR: f64 = 0.1;

/// Metres per square root of a second a robot may drift unexplained (standing robots too):
/// the process noise's floor, so the filter keeps following the measurements.
pub const DRIFT: f64 = 0.05;

/// Measurements a robot's pose filter takes before the team starts, when poses are noisy: a
/// standing robot's estimate is then off by about a quarter of one measurement's noise.
pub const SETTLE: u32 = 16;

struct RobotState {
    controller: WaypointController,
    /// The pose estimate and the time of the last measurement in it (the runtime's clock,
    /// seconds): the measurement itself when poses are exact, else filtered (see
    /// [`FleetRuntime::pose`]).
    pose: Option<(Pose2, f64)>,
    /// The estimate's variance per coordinate, m^2 (0 for exact poses).
    variance: f64,
    /// The last measurement, for the jump check.
    measured: Option<(Pose2, f64)>,
    /// Measurements in the estimate since the filter last started.
    samples: u32,
    battery: Option<f32>,
    linear_limit: f64,
    turn_limit: f64,
    drone: bool,
    /// Flying at the last tick (a drone given a height): it passes over ground robots.
    flying: bool,
    /// A drone's measured height (metres), when its pose carries one.
    height: Option<f64>,
    /// Its climb rate command, m/s (0 for ground robots).
    vertical: f64,
    /// The commands sent lately and when, oldest first: what the robot has been executing since
    /// its last pose was measured (dead reckoning).
    sent: std::collections::VecDeque<(f64, Twist2)>,
}

impl RobotState {
    /// Where the robot will be at `until`, from its pose measured at `at`: it executes each
    /// command `latency` after it was sent, and holds it until the next one acts.
    fn reckon(&self, pose: Pose2, at: f64, until: f64, latency: f64) -> Pose2 {
        let mut p = pose;
        let mut t = at;
        // The command acting at time t: the last sent at or before t - latency.
        let acting = |t: f64| {
            self.sent
                .iter()
                .rev()
                .find(|(sent, _)| *sent + latency <= t + 1e-12)
                .map_or(Twist2::ZERO, |&(_, c)| c)
        };
        while t < until - 1e-12 {
            // The next change of command, or the end.
            let next = self
                .sent
                .iter()
                .map(|(sent, _)| sent + latency)
                .find(|&change| change > t + 1e-12)
                .unwrap_or(until)
                .min(until);
            let c = acting(t);
            let h = next - t;
            let v = p.to_fixed(c.linear);
            p.x += v[0] * h;
            p.y += v[1] * h;
            p.yaw += c.angular * h;
            t = next;
        }
        p
    }
}

/// A fleet's control cycle.
pub struct FleetRuntime {
    team: FleetTeam,
    robots: Vec<RobotState>,
    filter: SafetyFilter,
    step_period: f64,
    pose_timeout: f64,
    command_latency: f64,
    pose_uncertainty: f64,
    min_separation: f64,
    goals: Vec<Goal>,
    /// When the next policy step is due; `None` before the first.
    next_step: Option<f64>,
    last_step: f64,
    last_tick: Option<f64>,
    estop: bool,
    /// Per pair (i < j, row-major), whether it has been at least `min_separation` apart.
    apart: Vec<bool>,
    pub log: SafetyLog,
}

impl FleetRuntime {
    pub fn new(file: &FleetFile, team: FleetTeam) -> FleetRuntime {
        let robots = file
            .robots
            .iter()
            .map(|r| {
                let limits = file.limits(r.base);
                RobotState {
                    controller: WaypointController::new(r.base, limits, file.step_period),
                    pose: None,
                    variance: 0.0,
                    measured: None,
                    samples: 0,
                    battery: None,
                    linear_limit: limits.linear,
                    turn_limit: limits.angular,
                    drone: r.species == env_sim::Species::Drone,
                    flying: false,
                    sent: Default::default(),
                    height: None,
                    vertical: 0.0,
                }
            })
            .collect::<Vec<_>>();
        let n = robots.len();
        FleetRuntime {
            team,
            robots,
            filter: SafetyFilter::new(&file.safety),
            step_period: file.step_period,
            pose_timeout: file.safety.pose_timeout,
            command_latency: file.safety.command_latency,
            pose_uncertainty: file.safety.pose_uncertainty,
            min_separation: file.safety.min_separation,
            goals: Vec::new(),
            next_step: None,
            last_step: 0.0,
            last_tick: None,
            estop: false,
            apart: vec![false; n * n],
            log: SafetyLog {
                min_distance: f64::INFINITY,
                ..SafetyLog::default()
            },
        }
    }

    pub fn team(&self) -> &FleetTeam {
        &self.team
    }

    /// A detector's report of a POI at `position` (the fleet's frame, metres): see
    /// [`FleetTeam::detect`].
    pub fn detect(&mut self, position: [f64; 2]) -> Result<Detection, DetectionRefusal> {
        self.team.detect(position)
    }

    /// The goals of the last policy step (empty before the first).
    pub fn goals(&self) -> &[Goal] {
        &self.goals
    }

    /// Whether the episode has been played to its last step.
    pub fn is_done(&self) -> bool {
        self.next_step.is_some() && self.team.is_done()
    }

    /// Whether the team has started (every robot had a pose at once).
    pub fn started(&self) -> bool {
        self.next_step.is_some()
    }

    /// Robot `k`'s pose, measured `now`. Refused, and not taken, when it is not finite or jumps.
    ///
    /// When the fleet file states a `pose_uncertainty` (three standard deviations of the
    /// measurement's noise), the positions are filtered: a Kalman filter per coordinate whose
    /// prediction is dead reckoning through the commands sent since the last measurement, with
    /// process noise [`RECKONING_ERROR`] of the predicted motion and [`DRIFT`]. Two robots a
    /// noise apart otherwise read each other's direction at random, and the separation filter
    /// moves them "apart" into each other. A measurement further than four standard deviations
    /// from the prediction restarts the filter from it. The heading is taken as measured.
    pub fn pose(&mut self, k: usize, pose: Pose2, now: f64) -> Result<(), PoseRefusal> {
        let sigma = self.pose_uncertainty / 3.0;
        let (timeout, latency) = (self.pose_timeout, self.command_latency);
        let r = &mut self.robots[k];
        if !(pose.x.is_finite() && pose.y.is_finite() && pose.yaw.is_finite()) {
            self.log.poses_refused += 1;
            return Err(PoseRefusal::NotFinite);
        }
        if let Some((last, at)) = r.measured {
            let seconds = (now - at).max(0.0);
            let metres = (pose.x - last.x).hypot(pose.y - last.y);
            if metres > 2.0 * r.linear_limit * seconds + JUMP_SLACK + 2.0 * self.pose_uncertainty {
                self.log.poses_refused += 1;
                return Err(PoseRefusal::Jump { metres, seconds });
            }
        }
        r.measured = Some((pose, now));
        let noise = sigma * sigma;
        let estimate = match r.pose {
            Some((estimate, at)) if noise > 0.0 && now - at <= timeout => {
                let predicted = r.reckon(estimate, at, now, latency);
                let moved = (predicted.x - estimate.x).hypot(predicted.y - estimate.y);
                let process =
                    (RECKONING_ERROR * moved).powi(2) + DRIFT * DRIFT * (now - at).max(0.0);
                let prior = r.variance + process;
                let (dx, dy) = (pose.x - predicted.x, pose.y - predicted.y);
                let spread = (prior + noise).sqrt();
                if dx.abs() > 4.0 * spread || dy.abs() > 4.0 * spread {
                    r.variance = noise;
                    r.samples = 1;
                    pose
                } else {
                    let gain = prior / (prior + noise);
                    r.variance = (1.0 - gain) * prior;
                    r.samples += 1;
                    Pose2 {
                        x: predicted.x + gain * dx,
                        y: predicted.y + gain * dy,
                        yaw: pose.yaw,
                    }
                }
            }
            _ => {
                r.variance = noise;
                r.samples = 1;
                pose
            }
        };
        r.pose = Some((estimate, now));
        Ok(())
    }

    /// A drone's measured height, metres (`pose.position.z`); a value that is not finite is
    /// ignored.
    pub fn height(&mut self, k: usize, z: f64) {
        if z.is_finite() {
            self.robots[k].height = Some(z);
        }
    }

    /// Robot `k`'s climb rate command at the last tick, m/s: a drone's height setpoint tracked
    /// proportionally within its speed limit (0 for a ground robot, or one not driven). It goes
    /// out as the command's `linear.z`.
    pub fn vertical(&self, k: usize) -> f64 {
        self.robots[k].vertical
    }

    /// Robot `k`'s battery, the fraction left.
    pub fn battery(&mut self, k: usize, fraction: f32) {
        self.robots[k].battery = Some(fraction);
    }

    /// The emergency stop: every robot halted at the next tick, and until it is released.
    pub fn set_estop(&mut self, on: bool) {
        self.estop = on;
    }

    pub fn estop(&self) -> bool {
        self.estop
    }

    /// Whether robot `k`'s pose is fresh at `now`.
    pub fn fresh(&self, k: usize, now: f64) -> bool {
        self.robots[k]
            .pose
            .is_some_and(|(_, at)| now - at <= self.pose_timeout)
    }

    /// The last pose of robot `k`, however old.
    pub fn last_pose(&self, k: usize) -> Option<Pose2> {
        self.robots[k].pose.map(|(p, _)| p)
    }

    fn readings(&self, now: f64) -> Vec<Reading> {
        (0..self.robots.len())
            .map(|k| Reading {
                pose: self.fresh(k, now).then(|| self.last_pose(k)).flatten(),
                battery: self.robots[k].battery,
            })
            .collect()
    }

    /// One tick at `now` (seconds, the clock poses are stamped on): the policy step if due, and
    /// every robot's command. `Ok(true)` when a policy step ran.
    pub fn tick(&mut self, now: f64, commands: &mut Vec<Twist2>) -> crate::Result<bool> {
        let n = self.robots.len();
        let dt = self.last_tick.map_or(0.0, |t| (now - t).max(0.0));
        self.last_tick = Some(now);
        let mut stepped = false;
        match self.next_step {
            None => {
                // Every robot seen, and its pose filter settled: robots a noise apart would
                // otherwise start by reading each other's direction at random.
                let settled = |r: &RobotState| self.pose_uncertainty == 0.0 || r.samples >= SETTLE;
                if (0..n).all(|k| self.fresh(k, now)) && self.robots.iter().all(settled) {
                    self.goals = self.team.start(&self.readings(now))?;
                    self.next_step = Some(now + self.step_period);
                    self.last_step = now;
                    stepped = true;
                }
            }
            Some(due) if now >= due && !self.team.is_done() => {
                self.goals = self.team.step(&self.readings(now));
                // A late step does not make the next one early.
                self.next_step = Some((due + self.step_period).max(now));
                self.last_step = now;
                stepped = true;
            }
            _ => {}
        }
        let done = self.is_done();
        let started = self.started();
        let overdue = started && !done && now - self.last_step > 2.0 * self.step_period;
        commands.clear();
        let mut bodies = Vec::with_capacity(n);
        let mut drives = Vec::with_capacity(n);
        for k in 0..n {
            let fresh = self.fresh(k, now);
            let goal = self.goals.get(k).filter(|g| g.active);
            let r = &mut self.robots[k];
            let (pose, at) = r.pose.map_or((Pose2::default(), now), |(p, at)| (p, at));
            // Where the robot is by the time this command acts: its pose was measured at `at`,
            // the command takes `command_latency` to arrive, and all that while it executes the
            // commands already sent. The margins are kept there (fast robots would close a
            // small separation between a pose and the command that answers it).
            let ahead = r.reckon(pose, at, now + self.command_latency, self.command_latency);
            let drive = match goal {
                Some(g) if fresh && !overdue && !self.estop && !done => Some(g.position),
                _ => None,
            };
            if started && !done && (!fresh || overdue) {
                self.log.watchdog_halts += 1;
            }
            // A drone flies once the team has given it a height, and climbs or sinks to it.
            r.flying = r.drone && goal.is_some_and(|g| g.height > 0.0);
            r.vertical = match (drive, goal, r.height) {
                (Some(_), Some(g), Some(z)) if r.drone => {
                    (4.0 / self.step_period * (g.height - z)).clamp(-r.linear_limit, r.linear_limit)
                }
                _ => 0.0,
            };
            bodies.push(Body {
                pose: ahead,
                base: r.controller.base(),
                driven: drive.is_some(),
                airborne: r.flying,
                turn_limit: r.turn_limit,
                speed_limit: r.linear_limit,
                // Three standard deviations of the estimate: the file's pose_uncertainty on a
                // first pose, less as the filter settles.
                uncertainty: 3.0 * r.variance.sqrt(),
            });
            drives.push(drive);
        }
        // A unicycle blocked head on heads along its margin instead of at its goal.
        let intents: Vec<[f64; 2]> = (0..n)
            .map(|k| match drives[k] {
                Some(goal) => self.robots[k].controller.intent(bodies[k].pose, goal),
                None => [0.0, 0.0],
            })
            .collect();
        let detours = self.filter.detours(&bodies, &intents);
        for k in 0..n {
            let r = &mut self.robots[k];
            let ahead = bodies[k].pose;
            // The controller steers from where the robot will be, so latency does not make it
            // overshoot.
            commands.push(match (drives[k], detours[k]) {
                (Some(_), Some(v)) => {
                    let detour = r.controller.goal_at_velocity(ahead, v);
                    r.controller.command(ahead, detour, dt)
                }
                (Some(goal), None) => r.controller.command(ahead, goal, dt),
                (None, _) => r.controller.halt(),
            });
        }
        self.filter.filter(&bodies, commands);
        let keep = self.pose_timeout + self.command_latency + 1.0;
        for (r, c) in self.robots.iter_mut().zip(commands.iter()) {
            r.controller.set_last(*c);
            r.sent.push_back((now, *c));
            while r.sent.front().is_some_and(|(t, _)| *t < now - keep) {
                r.sent.pop_front();
            }
        }
        self.watch_separation(now);
        Ok(stepped)
    }

    fn watch_separation(&mut self, now: f64) {
        let n = self.robots.len();
        for i in 0..n {
            let Some(p) = self.robots[i].pose.filter(|_| self.fresh(i, now)) else {
                continue;
            };
            for j in i + 1..n {
                let Some(q) = self.robots[j].pose.filter(|_| self.fresh(j, now)) else {
                    continue;
                };
                if self.robots[i].flying != self.robots[j].flying {
                    continue;
                }
                let d = (p.0.x - q.0.x).hypot(p.0.y - q.0.y);
                self.log.min_distance = self.log.min_distance.min(d);
                let apart = &mut self.apart[i * n + j];
                if d >= self.min_separation {
                    *apart = true;
                } else if *apart {
                    self.log.separation_violations += 1;
                    *apart = false;
                }
            }
        }
    }
}
