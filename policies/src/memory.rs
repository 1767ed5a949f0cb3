//! Agent memory: inputs a policy may read beyond its observation, each computed by the agent from
//! its own history alone (its earlier observations and actions, reset at each episode) and the
//! scenario's constants. The rules of the domain are unchanged: this is what the `greedy` script
//! already uses (a clock, its last readings, where it has been), given to a network.
//!
//! One [`AgentMemory`] per agent holds that history. Every path that runs a policy (the PPO
//! rollout, the island and mainland evaluations, `simulate --bundle`, the ROS agent node) keeps
//! one per agent and calls the same two functions, so an agent's inputs are the same bits in
//! each: [`AgentMemory::push_inputs`] before acting on the observation of a step, and
//! [`AgentMemory::record`] with the action it then sent.
//!
//! The features ([`MemoryFeature`]), appended after the observation (and the slot code), each
//! in [0, 1] before the policy's input map:
//! - `clock`: t / T, the fraction of the episode gone (one input). The energy budget, the timed
//!   POIs' value and the stations' schedule all run on it.
//! - `last-action`: the action the agent sent on the previous state, each component scaled from
//!   its range onto [0, 1] (three inputs; zeros at t = 0). A rover's observation radius and a
//!   drone's height are their last action, which no observation holds.
//! - `previous-sensors`: the sensor channels of the previous observation (none sensed at t = 0), so
//!   that two readings locate what one cannot. Rovers and comms only: a drone's camera is 900
//!   values, which would double its network for little.
//! - `trail`: where the agent has been, seen from where it is: of its earlier positions, how
//!   many lie within [`TRAIL_HERE`] of it, and how many in each quadrant out to [`TRAIL_NEAR`],
//!   each count n read as 1 - 0.8^n (five inputs). A rover that has stood on a spot has served
//!   what is there; this is the memory that lets it pass on.
//! - `locate`: where the strongest POI of each sensed kind lies, from two readings, as the
//!   `greedy` script finds it. A quadrant's density of one kind is v / d, and v, that kind's
//!   value on this state, is a constant of the scenario, so one reading gives the distance d;
//!   the previous state's reading, taken where the agent stood then, gives a second circle, and
//!   the quadrants pick one of their two meeting points. Per kind: whether it was found, then
//!   its offset from the agent over [`TRAIL_NEAR`], each of x and y mapped from [-1, 1] onto
//!   [0, 1] (three inputs a kind, nine in all). Two POIs of a kind in one quadrant, or an agent
//!   that did not move, find nothing. Rovers and comms only.
//! - `reach`: what `locate` finds, written as the move that lands on it: per kind, whether it
//!   was found, then its offset over the move's reach on each axis (the action's bound, 2),
//!   clamped to [-1, 1] and mapped onto [0, 1]. The squash maps a network output u onto the
//!   move 2 tanh(u), so driving onto a located POI is about an identity from these inputs to
//!   the move's outputs; `locate`'s offset over 10 needs weights twenty times larger for the
//!   last unit of a capture, where closeness is won. Beyond the reach it says the direction
//!   alone, which is all a full-speed move needs. Rovers and comms only.
//! - `served`: the POIs the rover has stood on are taken out of what it senses, as the `greedy`
//!   script ignores the POIs it has served. A kind's strongest quadrant density of at least that
//!   kind's value on the state (v / max(d, 1) >= v) says a POI of the kind lies within 1 of the
//!   rover, where its score is the whole value: the rover remembers it there, and from its next
//!   state on reads that kind's density as 0 in the quadrant the POI lies in (and in the one
//!   across an axis within 1 of it, where the remembered spot may err) whenever the spot is
//!   within its radius (its last radius action) and 1.5. A captured POI stays in the
//!   observation at full value, so without it a rover that homes on what it senses parks on a
//!   POI it has already scored; with it, homing is what the script does. No inputs are added:
//!   the observation's POI channels are read as masked, by the network and by `locate` and
//!   `reach`. Rovers only (stations and drones read their observation unchanged).
//! - `land`: a rover's move that would pass a POI its two readings locate (ahead of it, within
//!   [`LAND_CORRIDOR`] of the move's path, within one move) lands on it instead: the move the
//!   network sent becomes the move onto the POI (its radius is kept). No inputs are added; it
//!   shapes the action the agent sends and remembers, in every path alike. The network still
//!   chooses where to go and whether to stop or pass on; the one move it no longer has to
//!   learn is the step that ends on a POI, which a network whose move sits at the squash's
//!   bound does not make. Rovers only.
//!
//! `trail`, `locate`, `reach` and `served` place things by the agent's own position. Where the
//! observation does not end with it (`observe_position = false`), the agent dead-reckons it from
//! its own moves, as the `greedy` script does: from the world's centre, where every agent starts
//! within half the start square, each move clamped as the rules clamp it. Only differences of
//! positions are read, so the start's offset cancels; a wall that stops a move makes the one
//! error.

use crate::mlp::{Features, log1p};
use crate::policy::PolicySpec;
use env_sim::{ACTION_DIM, PoiKind, Scenario, Species, quadrant};
use serde::{Deserialize, Serialize};

/// One memory input group ([`Memory::features`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MemoryFeature {
    Clock,
    LastAction,
    PreviousSensors,
    Trail,
    Locate,
    Reach,
    Served,
    Land,
}

impl MemoryFeature {
    pub const ALL: [MemoryFeature; 8] = [
        MemoryFeature::Clock,
        MemoryFeature::LastAction,
        MemoryFeature::PreviousSensors,
        MemoryFeature::Trail,
        MemoryFeature::Locate,
        MemoryFeature::Reach,
        MemoryFeature::Served,
        MemoryFeature::Land,
    ];

    /// Its name in configs and bundles.
    pub fn name(self) -> &'static str {
        match self {
            MemoryFeature::Clock => "clock",
            MemoryFeature::LastAction => "last-action",
            MemoryFeature::PreviousSensors => "previous-sensors",
            MemoryFeature::Trail => "trail",
            MemoryFeature::Locate => "locate",
            MemoryFeature::Reach => "reach",
            MemoryFeature::Served => "served",
            MemoryFeature::Land => "land",
        }
    }

    /// Whether it reads what two sightings locate (`locate`, `reach`, `land`).
    fn locates(self) -> bool {
        matches!(
            self,
            MemoryFeature::Locate | MemoryFeature::Reach | MemoryFeature::Land
        )
    }
}

/// Earlier positions within this distance of the agent count as "here" in the trail: about one
/// step of travel (a step moves at most 2 * sqrt(2)).
pub const TRAIL_HERE: f32 = 2.0;
/// Earlier positions beyond [`TRAIL_HERE`] and within this distance count in their quadrant:
/// a rover's widest observation radius.
pub const TRAIL_NEAR: f32 = 10.0;
/// Trail inputs: here, then the four quadrants (NE, NW, SW, SE, as the sensors).
pub const TRAIL_DIM: usize = 5;
/// Locate inputs: found, x and y, for each POI kind.
pub const LOCATE_DIM: usize = 3 * PoiKind::COUNT;
/// How far beyond its radius a served spot still hides its quadrant: the spot may be a unit off
/// the POI, and a POI just outside the radius comes into it on the next move.
pub const SERVED_MARGIN: f32 = 1.5;
/// Within this of an axis a served spot also hides the quadrant across it.
pub const SERVED_AXIS: f32 = 1.0;
/// `land`: a move lands on a located POI ahead of it that lies within this of its path, about
/// a step of travel ([`TRAIL_HERE`]): the learned rovers' full-speed passes go by their POIs at
/// 2.2 to 2.5, so a corridor of a unit would leave most of them passing.
pub const LAND_CORRIDOR: f32 = 2.0;

/// What a policy remembers: the feature groups it reads and the scenario's constants they
/// need. Part of a policy's interface, so a bundle records it; empty (the default, and every
/// bundle before it) reads none.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Memory {
    /// Sorted, without repeats.
    pub features: Vec<MemoryFeature>,
    /// Steps per episode, T, the clock divides by.
    #[serde(default)]
    pub steps: u32,
    /// World width and height, which turn the observed position (x / W, y / H) back into
    /// distances for the trail.
    #[serde(default)]
    pub world: [f32; 2],
    /// Each POI kind's value at t = 0 (by [`PoiKind::index`]; 0 where the scenario has none; the
    /// largest over every stage of a staged one),
    /// from which `locate` reads a density as a distance. Timed POIs lose one a state.
    #[serde(default)]
    pub values: [f32; PoiKind::COUNT],
}

impl Memory {
    /// The memory of `features` (in any order) under `scenario`'s constants; none, the default,
    /// when `features` is empty (whatever the scenario, so that specs without memory compare
    /// equal across scenarios and through a bundle).
    pub fn new(features: &[MemoryFeature], scenario: &Scenario) -> Memory {
        if features.is_empty() {
            return Memory::default();
        }
        let mut features = features.to_vec();
        features.sort();
        features.dedup();
        Memory {
            features,
            steps: scenario.steps,
            world: [scenario.world.width, scenario.world.height],
            // Over every stage of a staged scenario: one spec on every stage.
            values: scenario.poi_values(),
        }
    }

    /// The value on state `t` of the POIs of kind `k`, as the scenario's rules give it.
    fn value(&self, k: usize, t: u32) -> f32 {
        if k == PoiKind::Timed.index() {
            (self.values[k] - t as f32).max(0.0)
        } else {
            self.values[k]
        }
    }

    pub fn is_empty(&self) -> bool {
        self.features.is_empty()
    }

    pub fn reads(&self, f: MemoryFeature) -> bool {
        self.features.contains(&f)
    }
}

/// The sensor channels a species' `previous-sensors` memory repeats (none for drones).
fn remembered_sensors(spec: &PolicySpec) -> usize {
    match spec.species {
        Species::Drone => 0,
        _ => spec.input_map().sensors,
    }
}

impl PolicySpec {
    /// How many inputs the memory adds after the observation and the slot code.
    pub fn memory_dim(&self) -> usize {
        self.memory
            .features
            .iter()
            .map(|f| match f {
                MemoryFeature::Clock => 1,
                MemoryFeature::LastAction => ACTION_DIM,
                MemoryFeature::PreviousSensors => remembered_sensors(self),
                MemoryFeature::Trail => TRAIL_DIM,
                MemoryFeature::Locate | MemoryFeature::Reach => match self.species {
                    Species::Drone => 0,
                    _ => LOCATE_DIM,
                },
                // It masks the observation, or shapes the move, and adds nothing.
                MemoryFeature::Served | MemoryFeature::Land => 0,
            })
            .sum()
    }

    /// Whether the network reads anything beyond the observation, so that its input rows are
    /// built ([`PolicySpec::push_input`]) rather than read where the observations lie.
    pub fn reads_beyond_observation(&self) -> bool {
        self.slot_input || !self.memory.is_empty()
    }
}

/// One agent's history, as its memory features need it. Starts empty; a step-0 observation
/// starts it again, so one memory serves an agent across episodes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AgentMemory {
    /// Whether anything was recorded since the episode began.
    started: bool,
    last_action: [f32; ACTION_DIM],
    /// The previous observation's sensors, stored as the value whose network input is
    /// log(1 + density) (see [`AgentMemory::record`]).
    previous: Vec<f32>,
    /// Earlier positions, in world units, oldest first.
    trail: Vec<[f32; 2]>,
    /// The previous observation as `locate` reads it: where the agent stood, and per POI kind
    /// the quadrant of its strongest density and that density (0: none sensed).
    sighted: Option<Sighting>,
    /// `served`: the spots where the agent stood within 1 of a POI, with the POI's kind index.
    served: Vec<([f32; 2], usize)>,
    /// `served`: the radius its last action chose, the one its next observation is read at.
    radius: f32,
    /// The state of the observation last read ([`AgentMemory::see`]).
    step: u32,
    /// Without the own position in the observation: where the agent's own moves put it, from
    /// the world's centre (where the agents start, within half the start square) on.
    reckoned: [f32; 2],
    /// A station that has settled never moves again: its reckoning stops.
    settled: bool,
    /// Scratch for the masked observation.
    pub(crate) seen: Vec<f32>,
}

/// Where an agent stood, and per POI kind the quadrant of its strongest density and that
/// density: what `locate` keeps of an observation.
type Sighting = ([f32; 2], [(usize, f32); PoiKind::COUNT]);

impl AgentMemory {
    /// Forgets the episode: what a new one starts from.
    pub fn reset(&mut self) {
        self.started = false;
        self.last_action = [0.0; ACTION_DIM];
        self.previous.clear();
        self.trail.clear();
        self.sighted = None;
        self.served.clear();
        self.radius = 0.0;
        self.step = 0;
        self.reckoned = [0.0; 2];
        self.settled = false;
    }

    /// Whether `spec` reads its observation through the `served` mask (rovers that remember
    /// what they served).
    pub fn masks(spec: &PolicySpec) -> bool {
        spec.species == Species::Rover && spec.memory.reads(MemoryFeature::Served)
    }

    /// Writes into `seen` the observation `obs` of state `step` as `spec` reads it: `obs` itself,
    /// or under `served` with the POIs the agent has served hidden. A step-0 observation
    /// forgets the last episode first.
    pub fn see(&mut self, spec: &PolicySpec, step: u32, obs: &[f32], seen: &mut Vec<f32>) {
        if !spec.memory.is_empty() && step == 0 {
            self.reset();
        }
        self.step = step;
        seen.clear();
        seen.extend_from_slice(obs);
        if Self::masks(spec) {
            self.hide_served(spec, seen);
        }
    }

    /// Zeroes, in the observation `obs`, each served POI's kind in the quadrant it lies in
    /// (and across an axis within [`SERVED_AXIS`] of it), when it lies within the radius and
    /// [`SERVED_MARGIN`].
    fn hide_served(&self, spec: &PolicySpec, obs: &mut [f32]) {
        if self.served.is_empty() || obs.len() < spec.input_map().sensors + 1 {
            return;
        }
        let here = self.here(spec, obs);
        let reach = self.radius + SERVED_MARGIN;
        for &(p, k) in &self.served {
            let (dx, dy) = (p[0] - here[0], p[1] - here[1]);
            if dx * dx + dy * dy > reach * reach {
                continue;
            }
            let ch = PoiKind::ALL[k].channel();
            let across = |a: f32| if a.abs() < SERVED_AXIS { -a } else { a };
            for sx in [dx, across(dx)] {
                for sy in [dy, across(dy)] {
                    obs[quadrant(sx, sy) * env_sim::DENSITY_CHANNELS + ch] = 0.0;
                }
            }
        }
    }

    /// Appends the memory inputs of `spec` for the observation `obs` of state `step` to `out`
    /// (nothing when `spec` reads no memory). A step-0 observation forgets the last episode
    /// first.
    pub fn push_inputs(&mut self, spec: &PolicySpec, step: u32, obs: &[f32], out: &mut Vec<f32>) {
        let m = &spec.memory;
        if m.is_empty() {
            return;
        }
        if step == 0 {
            self.reset();
        }
        self.step = step;
        for f in &m.features {
            match f {
                MemoryFeature::Clock => out.push(step as f32 / m.steps.max(1) as f32),
                MemoryFeature::LastAction => {
                    for c in 0..ACTION_DIM {
                        let (lo, hi) = (spec.low[c], spec.high[c]);
                        let v = if self.started {
                            ((self.last_action[c] - lo) / (hi - lo)).clamp(0.0, 1.0)
                        } else {
                            0.0
                        };
                        out.push(v);
                    }
                }
                MemoryFeature::PreviousSensors => {
                    let n = remembered_sensors(spec);
                    if self.started && self.previous.len() == n {
                        out.extend_from_slice(&self.previous);
                    } else {
                        // Nothing sensed yet: the stored form of zero densities.
                        out.extend(std::iter::repeat_n(remembered(spec.features, 0.0), n));
                    }
                }
                MemoryFeature::Trail => {
                    let here = self.here(spec, obs);
                    let mut counts = [0u32; TRAIL_DIM];
                    for p in &self.trail {
                        let (dx, dy) = (p[0] - here[0], p[1] - here[1]);
                        let d2 = dx * dx + dy * dy;
                        if d2 <= TRAIL_HERE * TRAIL_HERE {
                            counts[0] += 1;
                        } else if d2 <= TRAIL_NEAR * TRAIL_NEAR {
                            counts[1 + quadrant(dx, dy)] += 1;
                        }
                    }
                    out.extend(counts.iter().map(|&n| 1.0 - 0.8f32.powi(n as i32)));
                }
                MemoryFeature::Served | MemoryFeature::Land => {}
                MemoryFeature::Locate | MemoryFeature::Reach => {
                    if spec.species == Species::Drone {
                        continue;
                    }
                    // Locate's offsets over the widest radius; reach's over the move's bound.
                    let scale = if *f == MemoryFeature::Locate {
                        TRAIL_NEAR
                    } else {
                        spec.high[0]
                    };
                    let here = self.here(spec, obs);
                    for found in self.located(spec, step, obs, here) {
                        match found {
                            Some(p) => {
                                let rel = |a: f32, b: f32| {
                                    0.5 * (((a - b) / scale).clamp(-1.0, 1.0) + 1.0)
                                };
                                out.extend([1.0, rel(p[0], here[0]), rel(p[1], here[1])]);
                            }
                            None => out.extend([0.0, 0.5, 0.5]),
                        }
                    }
                }
            }
        }
    }

    /// Per POI kind, where its strongest POI lies, from the previous sighting and `obs` (seen
    /// at `here` on state `step`), if two readings find it.
    fn located(
        &self,
        spec: &PolicySpec,
        step: u32,
        obs: &[f32],
        here: [f32; 2],
    ) -> [Option<[f32; 2]>; PoiKind::COUNT] {
        let m = &spec.memory;
        let now = strongest(obs);
        let earlier = self.sighted.filter(|_| self.started && step > 0);
        std::array::from_fn(|k| {
            let (q, rho) = now[k];
            let (p0, then) = earlier?;
            let (q0, rho0) = then[k];
            let (v, v0) = (m.value(k, step), m.value(k, step - 1));
            if rho <= 1e-6 || rho0 <= 1e-6 || v <= 0.0 || v0 <= 0.0 {
                return None;
            }
            let d = (v / rho).max(1.0);
            if d <= 1.0 {
                return Some(here);
            }
            env_sim::locate_poi(p0, (v0 / rho0).max(1.0), q0, here, d, q)
        })
    }

    /// The agent saw `obs` (of the state its inputs were last pushed for) and sends `action`:
    /// under `land` the move is first landed ([`AgentMemory::land`], in place, so that what is
    /// sent is what is remembered); then what its next inputs remember is recorded. Every path
    /// that runs a policy calls it between the forward pass and the step.
    pub fn record(&mut self, spec: &PolicySpec, obs: &[f32], action: &mut [f32]) {
        let m = &spec.memory;
        if m.is_empty() {
            return;
        }
        let here = self.here(spec, obs);
        if Self::masks(spec) {
            // Remember what the observation, read as masked, says the rover stands on; then
            // record that masked reading, as it was read.
            let mut seen = std::mem::take(&mut self.seen);
            seen.clear();
            seen.extend_from_slice(obs);
            self.hide_served(spec, &mut seen);
            self.land(spec, &seen, here, action);
            self.record_seen(spec, &seen, here, action);
            self.serve(spec, &seen, here);
            self.radius = action[2].clamp(spec.low[2], spec.high[2]);
            self.seen = seen;
        } else {
            self.land(spec, obs, here, action);
            self.record_seen(spec, obs, here, action);
        }
        if !observes_position(spec, obs) {
            self.reckon(spec, here, action);
        }
    }

    /// `land` (rovers only): where the move of `action` would pass a POI that the two readings
    /// locate (from the previous sighting and `obs`, as read, taken at `here`), it lands on the
    /// POI instead. A located POI lands the move when it lies ahead of the move (its offset o
    /// has a positive projection on the move m), within [`LAND_CORRIDOR`] of the move's path
    /// (the segment from the rover to m's end), at least 1 away (nearer, its whole value is
    /// already scored), and within one move (each axis inside the action's range); of several,
    /// the nearest. The move becomes o, the radius is the network's. A rover that stops (m =
    /// 0) or turns away lands nowhere, so passing on stays the network's to choose; what the
    /// network no longer has to learn is the one move a full-speed sweep cannot make, the
    /// step that ends on a POI. The `greedy` script drives onto what it locates in the same way.
    fn land(&self, spec: &PolicySpec, obs: &[f32], here: [f32; 2], action: &mut [f32]) {
        if spec.species != Species::Rover || !spec.memory.reads(MemoryFeature::Land) {
            return;
        }
        let m = [
            action[0].clamp(spec.low[0], spec.high[0]),
            action[1].clamp(spec.low[1], spec.high[1]),
        ];
        let mm = m[0] * m[0] + m[1] * m[1];
        if mm <= 0.0 {
            return;
        }
        let mut best: Option<([f32; 2], f32)> = None;
        for p in self
            .located(spec, self.step, obs, here)
            .into_iter()
            .flatten()
        {
            let o = [p[0] - here[0], p[1] - here[1]];
            let oo = o[0] * o[0] + o[1] * o[1];
            let ahead = o[0] * m[0] + o[1] * m[1];
            let within = (0..2).all(|c| (spec.low[c]..=spec.high[c]).contains(&o[c]));
            if ahead <= 0.0 || oo < 1.0 || !within {
                continue;
            }
            let s = (ahead / mm).min(1.0);
            let (ex, ey) = (o[0] - s * m[0], o[1] - s * m[1]);
            if ex * ex + ey * ey <= LAND_CORRIDOR * LAND_CORRIDOR
                && best.is_none_or(|(_, d)| oo < d)
            {
                best = Some((o, oo));
            }
        }
        if let Some((o, _)) = best {
            action[0] = o[0];
            action[1] = o[1];
        }
    }

    /// The own position in world units: read from an observation that ends with it, else
    /// dead-reckoned ([`AgentMemory::reckon`]; the world's centre before the first move).
    fn here(&self, spec: &PolicySpec, obs: &[f32]) -> [f32; 2] {
        if observes_position(spec, obs) {
            let n = obs.len();
            let [w, h] = spec.memory.world;
            [obs[n - 2] * w, obs[n - 1] * h]
        } else if self.started {
            self.reckoned
        } else {
            let [w, h] = spec.memory.world;
            [0.5 * w, 0.5 * h]
        }
    }

    /// Without the own position (`observe_position = false`), where the move of `action`
    /// takes the agent from `here`, as the rules move it: the move clamped into its range,
    /// then into the world; a station that settles does not move on that step or ever after.
    /// The script dead-reckons the same way. The estimate is off by the start's offset from
    /// the centre, which differences of positions (what the memory reads) cancel, until a
    /// wall stops a move the estimate lets through, or the reverse.
    fn reckon(&mut self, spec: &PolicySpec, here: [f32; 2], action: &[f32]) {
        if spec.species == Species::Comms && (self.settled || action[2] >= 0.5) {
            self.settled = true;
            self.reckoned = here;
            return;
        }
        let [w, h] = spec.memory.world;
        let dx = action[0].clamp(spec.low[0], spec.high[0]);
        let dy = action[1].clamp(spec.low[1], spec.high[1]);
        self.reckoned = [(here[0] + dx).clamp(0.0, w), (here[1] + dy).clamp(0.0, h)];
    }

    /// `served`: the kinds whose strongest density in `obs` (as read) says a POI of them lies
    /// within 1 of the agent, remembered at the agent's spot.
    fn serve(&mut self, spec: &PolicySpec, obs: &[f32], here: [f32; 2]) {
        if obs.len() < spec.input_map().sensors + 1 || obs.iter().all(|&x| x == 0.0) {
            return;
        }
        for (k, (_, rho)) in strongest(obs).into_iter().enumerate() {
            let v = spec.memory.value(k, self.step);
            // v / max(d, 1) >= v: d <= 1 (the slack absorbs the simulator's rounding).
            if v > 0.0 && rho >= v * (1.0 - 1e-5) {
                let known = self.served.iter().any(|&(p, j)| {
                    j == k && (p[0] - here[0]).powi(2) + (p[1] - here[1]).powi(2) <= 1.0
                });
                if !known {
                    self.served.push((here, k));
                }
            }
        }
    }

    fn record_seen(&mut self, spec: &PolicySpec, obs: &[f32], here: [f32; 2], action: &[f32]) {
        let m = &spec.memory;
        self.started = true;
        if m.reads(MemoryFeature::LastAction) {
            self.last_action.copy_from_slice(&action[..ACTION_DIM]);
        }
        if m.reads(MemoryFeature::PreviousSensors) {
            let n = remembered_sensors(spec);
            self.previous.clear();
            // Stored so that the input map gives the network log(1 + density), as it does for
            // the current sensors: the map reads inputs past the observation as state.
            self.previous
                .extend(obs[..n].iter().map(|&v| remembered(spec.features, v)));
        }
        if m.reads(MemoryFeature::Trail) {
            self.trail.push(here);
        }
        if m.features.iter().any(|f| f.locates()) && spec.species != Species::Drone {
            self.sighted = Some((here, strongest(obs)));
        }
    }
}

/// Per POI kind, the quadrant of its strongest density in a rover's or station's observation
/// and that density (the first quadrant of the largest; 0 where nothing of the kind is sensed).
fn strongest(obs: &[f32]) -> [(usize, f32); PoiKind::COUNT] {
    std::array::from_fn(|k| {
        let ch = PoiKind::ALL[k].channel();
        (0..4).fold((0, 0.0f32), |best, q| {
            let rho = obs[q * env_sim::DENSITY_CHANNELS + ch];
            if rho > best.1 { (q, rho) } else { best }
        })
    })
}

/// A sensor value `v` as the previous-sensors memory stores it: the value whose network input
/// under `features` is log(1 + v), as the current sensors' is (the input map reads inputs past
/// the observation as state: `2x - 1` under `log1p-sensors`, `log(1 + x)` under `log1p`).
fn remembered(features: Features, v: f32) -> f32 {
    match features {
        Features::Log1p => v,
        Features::Log1pSensors => 0.5 * (log1p(v) + 1.0),
    }
}

/// Whether `obs` ends with the own position (x / W, y / H): sensors, the energy fraction, then
/// the position.
fn observes_position(spec: &PolicySpec, obs: &[f32]) -> bool {
    obs.len() >= spec.input_map().sensors + 3
}
