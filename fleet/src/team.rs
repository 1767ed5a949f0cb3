//! A trained team playing on a fleet's poses: one episode of the simulator whose agents stand
//! where the robots were measured ([`EnvBatch::reset_to`], [`EnvBatch::step_to`]), its
//! observations the simulator's own sensors on that state, its actions the bundle's, each turned
//! into a goal in the arena's frame for the robot's controller.
//!
//! A policy step reads every robot's latest pose. A robot without a fresh one counts as lost:
//! inactive to the others (it is not sensed, it captures nothing, it is sent no goal) until its
//! pose comes back, when it rejoins where it is. Given the poses `mcaa simulate` would reach, the
//! team plays `simulate`'s episode, bit for bit (a test holds it).

use crate::control::Pose2;
use crate::error::{Error, Result};
use crate::file::{Detections, FleetFile, PoiSource};
use crate::frames::MapFrame;
use env_sim::scripted::TeamPolicy;
use env_sim::{
    ACTION_DIM, EnvBatch, EnvState, PerSpecies, PoiGroup, Scenario, Species, StepOutput, TeamSpec,
    agent_id,
};
use policies::TeamBundle;

/// What the fleet knows of one robot when a policy step runs.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Reading {
    /// Its pose in the arena's frame, `None` when stale or never seen (the robot is lost).
    pub pose: Option<Pose2>,
    /// The fraction of its battery left (`sensor_msgs/BatteryState.percentage`), if it reports.
    pub battery: Option<f32>,
}

/// What one robot is to do until the next policy step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Goal {
    /// Where its move ends, in the arena's frame (metres); where it is when it holds.
    pub position: [f64; 2],
    /// A drone's height setpoint, metres; 0 for the others.
    pub height: f64,
    /// A station that has settled: it holds its place for good.
    pub settled: bool,
    /// Whether it plays on: false for a robot lost, out of energy, or the episode over.
    pub active: bool,
}

/// What a detector's report did ([`FleetTeam::detect`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Detection {
    /// A new POI, in this slot of the episode's POIs; it counts from the next policy step (or
    /// from the first state, reported before the team starts).
    Placed { poi: usize },
    /// A POI already known (the fleet file's, or one placed), within `merge_within` of the
    /// report: nothing changes.
    Known { poi: usize },
}

/// Why a detector's report was not taken.
#[derive(Clone, Debug, PartialEq)]
pub enum DetectionRefusal {
    /// The fleet file has no `detections`.
    NotExpected,
    /// Every slot held back for detections has been placed.
    Full {
        capacity: usize,
    },
    NotFinite,
    /// It lies outside the scenario's world, seen through the fleet's frame.
    Outside {
        position: [f64; 2],
    },
    /// The episode has had its last step.
    Over,
}

impl std::fmt::Display for DetectionRefusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DetectionRefusal::NotExpected => {
                write!(f, "a detection, and the fleet file has no `detections`")
            }
            DetectionRefusal::Full { capacity } => write!(
                f,
                "a new POI, and all {capacity} of `detections.capacity` are placed"
            ),
            DetectionRefusal::NotFinite => write!(f, "a detection that is not finite"),
            DetectionRefusal::Outside { position } => {
                write!(f, "a detection at {position:?} m, outside the world")
            }
            DetectionRefusal::Over => write!(f, "a detection after the episode's last step"),
        }
    }
}

/// The POI slots a fleet file holds back for detections, and how many are placed.
#[derive(Clone, Debug)]
struct Reserve {
    spec: Detections,
    /// The first held-back slot among the episode's POIs; they run to the end.
    first: usize,
    placed: usize,
    /// Reports taken before the team started (world units), placed at its start.
    pending: Vec<[f32; 2]>,
}

/// One episode of a bundle on a fleet.
pub struct FleetTeam {
    scenario: Scenario,
    frame: MapFrame,
    seed: u64,
    /// Each robot's (species, row in the batch), in the fleet file's order.
    rows: Vec<(Species, usize)>,
    batch: EnvBatch,
    out: StepOutput,
    actions: PerSpecies<Vec<f32>>,
    /// The actions that produced the current state (what a recording writes beside it).
    played: PerSpecies<Vec<f32>>,
    policy: Box<dyn TeamPolicy>,
    /// Robots this team made inactive for a lost pose, and may make active again.
    lost: Vec<bool>,
    started: bool,
    reserve: Option<Reserve>,
}

impl FleetTeam {
    /// The team of `bundle` (named `name` in errors) on the fleet of `file`. The POIs are the
    /// file's (moved into the world through its frame) or those the scenario places for the
    /// file's seed; `seed`, when given, stands in for the file's.
    pub fn new(
        file: &FleetFile,
        bundle: &TeamBundle,
        name: &str,
        seed: Option<u64>,
    ) -> Result<FleetTeam> {
        let slots: Vec<String> = bundle
            .meta
            .slots
            .iter()
            .map(|s| s.agent_id.clone())
            .collect();
        FleetTeam::build(file, &slots, name, bundle.team(), seed, |batch| {
            let controller = bundle
                .controller(batch)
                .map_err(|source| Error::Bundle { source })?;
            Ok(Box::new(controller))
        })
    }

    /// A built-in team (`greedy`, ...) on the fleet, playing the scenario's own team: a fleet
    /// tried out before any bundle is trained.
    pub fn scripted(
        file: &FleetFile,
        policy: Box<dyn TeamPolicy>,
        name: &str,
        seed: Option<u64>,
    ) -> Result<FleetTeam> {
        let team = file.scenario.team;
        let slots: Vec<String> = Species::ALL
            .into_iter()
            .flat_map(|s| (0..team.count(s)).map(move |i| agent_id(s, i)))
            .collect();
        let name = format!("{name} (the scenario's team)");
        FleetTeam::build(file, &slots, &name, team, seed, |_| Ok(policy))
    }

    fn build(
        file: &FleetFile,
        slots: &[String],
        name: &str,
        team: TeamSpec,
        seed: Option<u64>,
        policy: impl FnOnce(&EnvBatch) -> Result<Box<dyn TeamPolicy>>,
    ) -> Result<FleetTeam> {
        file.check_slots(slots, name)
            .map_err(|reason| Error::Team { reason })?;
        let mut scenario = file.scenario.clone();
        let seed = match &file.pois {
            PoiSource::Seed(s) => seed.unwrap_or(*s),
            PoiSource::Listed(pois) => {
                let (w, h) = (scenario.world.width, scenario.world.height);
                let mut groups = Vec::with_capacity(pois.len());
                for (k, p) in pois.iter().enumerate() {
                    let [x, y] = file.frame.to_world(p.position);
                    if !(0.0..=w).contains(&x) || !(0.0..=h).contains(&y) {
                        return Err(Error::Team {
                            reason: format!(
                                "pois[{k}] at {:?} m is at ({x}, {y}) in the world, outside its {w} x {h}",
                                p.position
                            ),
                        });
                    }
                    groups.push(PoiGroup {
                        count: 1,
                        value: p.value,
                        coupling: p.coupling,
                        timed: p.kind == env_sim::PoiKind::Timed,
                        low_power: p.kind == env_sim::PoiKind::LowPower,
                        positions: Some(vec![[x, y]]),
                    });
                }
                scenario.pois = groups;
                seed.unwrap_or(0)
            }
        };
        // Detections get slots of their own after the scenario's POIs, at fixed places (so that
        // the episode seed draws the scenario's POIs as `simulate` does), worth nothing until
        // placed.
        let first = scenario.pois.iter().map(|g| g.count).sum::<usize>();
        if let Some(d) = &file.detections {
            scenario.pois.push(PoiGroup {
                count: d.capacity,
                value: d.value,
                coupling: d.coupling,
                timed: d.kind == env_sim::PoiKind::Timed,
                low_power: d.kind == env_sim::PoiKind::LowPower,
                positions: Some(vec![[0.0, 0.0]; d.capacity]),
            });
        }
        let mut batch =
            EnvBatch::new(&scenario, vec![team]).map_err(|source| Error::Env { source })?;
        let reserve = file.detections.clone().map(|spec| {
            for k in first..first + spec.capacity {
                batch.place_poi(0, k, [0.0, 0.0], 0.0);
            }
            Reserve {
                spec,
                first,
                placed: 0,
                pending: Vec::new(),
            }
        });
        let policy = policy(&batch)?;
        let rows = file
            .robots
            .iter()
            .map(|r| {
                let index = r.slot.rsplit('_').next().and_then(|i| i.parse().ok());
                (
                    r.species,
                    index.expect("check_slots passed: slots are species_index"),
                )
            })
            .collect();
        Ok(FleetTeam {
            out: batch.new_output(),
            actions: batch.new_actions(),
            played: batch.new_actions(),
            lost: vec![false; file.robots.len()],
            scenario,
            frame: file.frame.clone(),
            seed,
            rows,
            batch,
            policy,
            started: false,
            reserve,
        })
    }

    /// A detector's report of a POI at `position` (the fleet's frame, metres): a new POI in
    /// the next slot held back for detections, or one already known within `merge_within`.
    pub fn detect(
        &mut self,
        position: [f64; 2],
    ) -> std::result::Result<Detection, DetectionRefusal> {
        let Some(reserve) = self.reserve.as_mut() else {
            return Err(DetectionRefusal::NotExpected);
        };
        if !(position[0].is_finite() && position[1].is_finite()) {
            return Err(DetectionRefusal::NotFinite);
        }
        if self.started && self.batch.is_done() {
            return Err(DetectionRefusal::Over);
        }
        let [x, y] = self.frame.to_world(position);
        let (w, h) = (self.scenario.world.width, self.scenario.world.height);
        if !((0.0..=w).contains(&x) && (0.0..=h).contains(&y)) {
            return Err(DetectionRefusal::Outside { position });
        }
        let within = self.frame.length_to_world(reserve.spec.merge_within);
        let near = |p: [f32; 2]| (p[0] - x).hypot(p[1] - y) <= within;
        // What is known: before the start, the reports waiting (the scenario's own POIs are not
        // placed yet); after it, every POI but the slots still held back.
        let known = if self.started {
            let pois = self.batch.pois();
            (0..reserve.first + reserve.placed).find(|&k| near([pois.x[k], pois.y[k]]))
        } else {
            reserve
                .pending
                .iter()
                .position(|&p| near(p))
                .map(|i| reserve.first + i)
        };
        if let Some(poi) = known {
            return Ok(Detection::Known { poi });
        }
        let taken = reserve.placed + reserve.pending.len();
        if taken == reserve.spec.capacity {
            return Err(DetectionRefusal::Full {
                capacity: reserve.spec.capacity,
            });
        }
        let poi = reserve.first + taken;
        if self.started {
            self.batch.place_poi(0, poi, [x, y], reserve.spec.value);
            reserve.placed += 1;
        } else {
            reserve.pending.push([x, y]);
        }
        Ok(Detection::Placed { poi })
    }

    /// The scenario played: the file's, with its POIs when it lists them.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The episode seed (the POIs' when the scenario places them).
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Policy steps taken; the state's number.
    pub fn t(&self) -> u32 {
        self.batch.t()
    }

    /// Whether the episode has had all its steps (or not yet started).
    pub fn is_done(&self) -> bool {
        !self.started || self.batch.is_done()
    }

    /// The world's state now, as the simulator records it (`/env/state`, bags).
    pub fn state(&self, episode: u32) -> EnvState {
        self.batch.snapshot(0, episode)
    }

    /// The episode as the simulator holds it: the batch (one episode), its observations, and
    /// the actions that produced the current state (zeros on state 0). What a recording writes.
    pub fn played(&self) -> (&EnvBatch, &StepOutput, &PerSpecies<Vec<f32>>) {
        (&self.batch, &self.out, &self.played)
    }

    /// The robots' positions in the world, where the readings have one.
    fn positions(&self, readings: &[Reading]) -> PerSpecies<Vec<[f32; 2]>> {
        let mut p = PerSpecies::from_fn(|s| vec![[f32::NAN; 2]; self.batch.agent_count(s)]);
        for (&(s, i), r) in self.rows.iter().zip(readings) {
            if let Some(pose) = r.pose {
                p[s][i] = self.frame.to_world(pose.position());
            }
        }
        p
    }

    /// State 0 where the robots stand, and every robot's first goal. Refused when a robot has
    /// no pose: a team does not start blind.
    pub fn start(&mut self, readings: &[Reading]) -> Result<Vec<Goal>> {
        assert_eq!(readings.len(), self.rows.len(), "one reading a robot");
        if let Some(k) = readings.iter().position(|r| r.pose.is_none()) {
            return Err(Error::Team {
                reason: format!("robot {k} has no pose to start from"),
            });
        }
        let positions = self.positions(readings);
        // Reports taken before the start are POIs from the first state on: their slots get
        // their places and values before the reset (which keeps fixed places as they are).
        if let Some(r) = self.reserve.as_mut() {
            for (i, p) in std::mem::take(&mut r.pending).into_iter().enumerate() {
                self.batch.place_poi(0, r.first + i, p, r.spec.value);
                r.placed += 1;
            }
        }
        self.batch
            .reset_to(&[self.seed], &positions, &mut self.out)
            .map_err(|source| Error::Env { source })?;
        self.lost.fill(false);
        self.started = true;
        self.policy.reset(&self.batch);
        self.read_batteries(readings);
        Ok(self.act())
    }

    /// One policy step: the last goals' moves taken to where the robots now are, the new
    /// state, the new goals. Robots without a pose are lost for this step.
    ///
    /// # Panics
    /// Before [`FleetTeam::start`] or after the last step.
    pub fn step(&mut self, readings: &[Reading]) -> Vec<Goal> {
        assert_eq!(readings.len(), self.rows.len(), "one reading a robot");
        for (k, (&(s, i), r)) in self.rows.iter().zip(readings).enumerate() {
            match (r.pose.is_some(), self.lost[k]) {
                (false, false) if self.batch.agents(s).active[i] => {
                    self.batch.deactivate(s, i);
                    self.lost[k] = true;
                }
                (true, true) => {
                    self.batch.reactivate(s, i);
                    self.lost[k] = false;
                }
                _ => {}
            }
        }
        let positions = self.positions(readings);
        self.batch.step_to(&self.actions, &positions, &mut self.out);
        self.played.clone_from(&self.actions);
        self.read_batteries(readings);
        self.act()
    }

    /// The batteries' energies into the state, and the observations read again with them.
    fn read_batteries(&mut self, readings: &[Reading]) {
        let mut any = false;
        for (&(s, i), r) in self.rows.iter().zip(readings) {
            if let Some(f) = r.battery {
                self.batch.set_energy_fraction(s, i, f);
                any = true;
            }
        }
        if any {
            self.batch.reobserve(&mut self.out);
        }
    }

    /// The bundle's actions on the current state, and each robot's goal from its own.
    fn act(&mut self) -> Vec<Goal> {
        let done = self.batch.is_done();
        if !done {
            self.policy.act(&self.batch, &self.out, &mut self.actions);
        }
        let (w, h) = (self.scenario.world.width, self.scenario.world.height);
        self.rows
            .iter()
            .map(|&(s, i)| {
                let a = self.batch.agents(s);
                let here = [a.x[i], a.y[i]];
                let active = a.active[i] && !done;
                let row = &self.actions[s][i * ACTION_DIM..(i + 1) * ACTION_DIM];
                let [dx, dy, u] = s.clamp_action([row[0], row[1], row[2]]);
                let settled = s == Species::Comms && (a.settled[i] || u >= 0.5);
                let target = if active && !settled {
                    [(here[0] + dx).clamp(0.0, w), (here[1] + dy).clamp(0.0, h)]
                } else {
                    here
                };
                Goal {
                    position: self.frame.to_map(target),
                    height: if s == Species::Drone && active {
                        self.frame.length_to_map(u)
                    } else {
                        self.frame.length_to_map(a.z[i])
                    },
                    settled,
                    active,
                }
            })
            .collect()
    }
}
