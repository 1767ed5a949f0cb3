use super::{QUADRANT_DIR, TeamPolicy, Walls, step_towards};
use crate::batch::{EnvBatch, StepOutput};
use crate::observe::quadrant;
use crate::poi::PoiKind;
use crate::scenario::Scenario;
use crate::species::{
    ACTION_DIM, DENSITY_CHANNELS, DENSITY_OBS_DIM, DRONE_OBS_DIM, PerSpecies, Species,
};

/// The strongest team a script on a learned policy's information can be: the bar.
///
/// Every agent acts on its own observation and its memory of earlier ones, its own position and
/// energy, its slot in the team, and the rules and constants of the scenario (world size,
/// episode length, team size, start energies, POI values and coupling): what a learned policy
/// sees or is trained under, and nothing of where the POIs lie. The team follows one plan that
/// every member knows:
///
/// - **comms** fly each to its own cover point (a lattice over the world, one point per
///   station), settle there, and cover radius 15 from then on;
/// - **rovers** travel in packs of c (the coupling; alone when c = 1), each pack sweeping on its
///   own heading at the radius its energy affords. A sensed POI is located from two
///   observations (its density v / d gives the distance when its value v is known; a sidestep
///   gives a second circle) and driven to; once it has been reached under a station's cover the
///   rover remembers it and passes on, ignoring it from then on, instead of parking on it. POIs
///   that no station will cover are ignored;
/// - **drones** sweep horizontal lanes two footprints apart, at the height their energy allows,
///   detecting the low-power POIs that rovers cannot see.
///
/// [`super::GreedyBasicTeam`] is the first version (rovers home on the quadrant with the most
/// value and park, stations spread out and settle), kept for comparison.
pub struct GreedyTeam {
    width: f32,
    height: f32,
    steps: u32,
    observe_position: bool,
    require_comms: bool,
    start_energy: PerSpecies<Option<f32>>,
    initial_radius: f32,
    /// Base value of the POIs of each sensed channel (by [`PoiKind::index`]); 0 when the
    /// scenario has none.
    values: [f32; PoiKind::COUNT],
    coupling: usize,
    /// The plan of each episode: where its stations settle and when.
    plans: Vec<Plan>,
    memory: PerSpecies<Vec<Memory>>,
    t: u32,
}

#[derive(Clone, Debug, Default)]
struct Plan {
    covers: Vec<[f32; 2]>,
    /// State from which each cover point is covered.
    ready: Vec<u32>,
    /// Rovers per pack and packs, in slot order: rover slot i is in pack i % packs.
    packs: usize,
    rovers: usize,
    /// The discs the rovers sweep: the cover points, or a lattice of four without stations.
    discs: Vec<[f32; 2]>,
}

#[derive(Clone, Copy, Debug)]
struct Poi {
    pos: [f32; 2],
    channel: usize,
}

#[derive(Clone, Copy, Debug)]
struct Probe {
    pos: [f32; 2],
    distance: f32,
    quadrant: usize,
    channel: usize,
    t: u32,
}

#[derive(Clone, Debug, Default)]
struct Memory {
    episode: usize,
    slot: usize,
    heading: [f32; 2],
    /// Where the agent believes it is: read from the observation when it holds the position,
    /// dead-reckoned from its own moves otherwise.
    pos: [f32; 2],
    /// The radius of the observation being read: the one the last action chose.
    radius: f32,
    target: Option<Poi>,
    probe: Option<Probe>,
    /// POIs served (or not worth serving): their signal is ignored.
    known: Vec<Poi>,
    /// Targets reached with no POI there in a row: the estimate was fooled by two POIs.
    misses: u32,
    explore_left: u32,
    settled: bool,
    /// The sweep's ring radius, the angle about its disc's centre last step, and how far round
    /// the ring it has gone.
    ring: f32,
    last_angle: Option<f32>,
    turned: f32,
}

/// Speed per axis of a full diagonal step.
const FULL: f32 = 2.0;
const SETTLED_RADIUS: f32 = 15.0;
/// A rover closer than this to its target is on it.
const ON_TARGET: f32 = 0.5;
/// The sidestep that gives a sensed POI's second distance.
const PROBE_STEP: f32 = 1.5;
/// Steps of sweeping after two misses in a row, before homing again.
const EXPLORE_AFTER_MISSES: u32 = 4;
/// Rovers of a pack meet this far out from the centre, on their pack's heading.
const MEETING_DISTANCE: f32 = 7.0;

impl GreedyTeam {
    pub fn new(scenario: &Scenario) -> Self {
        let mut values = [0.0f32; PoiKind::COUNT];
        let mut coupling = 1;
        for g in &scenario.pois {
            let channel = g.kind().index();
            values[channel] = values[channel].max(g.value);
            coupling = coupling.max(g.coupling as usize);
        }
        GreedyTeam {
            width: scenario.world.width,
            height: scenario.world.height,
            steps: scenario.steps,
            observe_position: scenario.observe_position,
            require_comms: scenario.require_comms,
            start_energy: PerSpecies::from_fn(|s| scenario.start_energy(s)),
            initial_radius: scenario
                .rover
                .fixed_radius
                .unwrap_or(scenario.rover.initial_radius),
            values,
            coupling,
            plans: Vec::new(),
            memory: PerSpecies::default(),
            t: 0,
        }
    }

    fn centre(&self) -> [f32; 2] {
        [self.width / 2.0, self.height / 2.0]
    }

    /// One cover point per station: the centres of a grid of near-square cells over the world,
    /// the last row holding what is left.
    fn cover_points(&self, n: usize) -> Vec<[f32; 2]> {
        cover_cells(n, self.width, self.height)
    }

    /// Whether a POI at `p` is (`Some(true)`), will be (`Some(false)`), or will never be
    /// (`None`) under a settled station's cover on state `t`.
    fn covered(&self, plan: &Plan, p: [f32; 2], t: u32) -> Option<bool> {
        if !self.require_comms {
            return Some(true);
        }
        let mut later = false;
        for (c, &ready) in plan.covers.iter().zip(&plan.ready) {
            if dist(*c, p) <= SETTLED_RADIUS - 1.0 {
                if t >= ready {
                    return Some(true);
                }
                later = true;
            }
        }
        later.then_some(false)
    }

    fn walls(&self) -> Walls {
        Walls {
            width: self.width,
            height: self.height,
        }
    }

    /// Rounded to 1/256 unit: rovers of a pack stand on the same spot up to a rounding of the
    /// last bit, and must read it alike to decide alike.
    fn position(&self, obs: &[f32], base: usize, mem: &Memory) -> [f32; 2] {
        if self.observe_position {
            let snap = |v: f32| (v * 256.0).round() / 256.0;
            [
                snap(obs[base] * self.width),
                snap(obs[base + 1] * self.height),
            ]
        } else {
            mem.pos
        }
    }

    /// Energy that may be spent per remaining step to last the episode, with a margin so that
    /// rounding never leaves the last step unpaid.
    fn budget(&self, s: Species, energy_fraction: f32) -> f32 {
        match self.start_energy[s] {
            Some(e0) => {
                0.98 * e0 * energy_fraction / (self.steps.saturating_sub(self.t)).max(1) as f32
            }
            None => f32::INFINITY,
        }
    }

    /// The value on state `t` of the POIs sensed on `channel`.
    fn value(&self, channel: usize, t: u32) -> f32 {
        if channel == PoiKind::Timed.index() {
            (self.values[channel] - t as f32).max(0.0)
        } else {
            self.values[channel]
        }
    }

    /// The radius a rover may hold at full speed for the rest of the episode: every rover of
    /// a pack holds the same one, so that the pack senses alike and stays together.
    fn pack_radius(&self) -> f32 {
        let per_step = match self.start_energy[Species::Rover] {
            Some(e0) => 0.98 * e0 / self.steps.max(1) as f32,
            None => f32::INFINITY,
        };
        ((per_step - 0.3 * FULL * std::f32::consts::SQRT_2) / 0.5).clamp(3.0, 10.0)
    }

    fn rover(&self, obs: &[f32], mem: &mut Memory, act: &mut [f32]) {
        let plan = &self.plans[mem.episode];
        let pos = self.position(obs, DENSITY_OBS_DIM, mem);
        mem.pos = pos;
        let t = self.t;
        let pack = mem.slot % plan.packs.max(1);
        let (dx, dy) = 'mv: {
            // A pack first gathers on its meeting point, one step's reach out of the start square.
            if self.coupling > 1 {
                let meet = self.meeting_point(plan, pack);
                let meet_by = (MEETING_DISTANCE + 8.0) / FULL;
                if (t as f32) < meet_by {
                    break 'mv toward(pos, meet);
                }
            }
            let sensed = self.sensed(obs, mem);
            if let Some(target) = mem.target {
                if dist(target.pos, pos) <= ON_TARGET {
                    let there = sensed
                        .iter()
                        .any(|&(_, c, rho)| c == target.channel && rho >= 0.8 * self.value(c, t));
                    match self.covered(plan, target.pos, t) {
                        Some(false) if there => break 'mv (0.0, 0.0),
                        _ => {
                            mem.target = None;
                            if there {
                                mem.known.push(target);
                                mem.misses = 0;
                            } else {
                                mem.misses += 1;
                                if mem.misses >= 2 {
                                    mem.misses = 0;
                                    mem.explore_left = EXPLORE_AFTER_MISSES;
                                }
                            }
                        }
                    }
                } else {
                    break 'mv toward(pos, target.pos);
                }
            }
            if mem.explore_left == 0 {
                let best = sensed
                    .iter()
                    .copied()
                    .filter(|&(_, c, rho)| rho > 1e-6 && self.value(c, t) > 0.0)
                    .max_by(|a, b| a.2.total_cmp(&b.2));
                if let Some((q, c, rho)) = best {
                    let d = (self.value(c, t) / rho).max(1.0);
                    let located = if d <= 1.0 {
                        Some(pos)
                    } else {
                        mem.probe
                            .filter(|p| p.channel == c && p.t + 1 == t)
                            .and_then(|p| locate(p, pos, d, q))
                    };
                    mem.probe = None;
                    match located {
                        Some(p) => {
                            let poi = Poi {
                                pos: [p[0].clamp(0.0, self.width), p[1].clamp(0.0, self.height)],
                                channel: c,
                            };
                            if self.covered(plan, poi.pos, t).is_some() {
                                mem.target = Some(poi);
                                break 'mv toward(pos, poi.pos);
                            }
                            mem.known.push(poi);
                        }
                        None => {
                            // A sidestep along x, towards the POI's side: the second circle
                            // then meets the first on either side of the line of the step,
                            // and the quadrant tells which.
                            mem.probe = Some(Probe {
                                pos,
                                distance: d,
                                quadrant: q,
                                channel: c,
                                t,
                            });
                            let sx = QUADRANT_DIR[q][0].signum() * PROBE_STEP.min(d);
                            break 'mv (sx, 0.0);
                        }
                    }
                }
            }
            mem.explore_left = mem.explore_left.saturating_sub(1);
            self.orbit(plan, mem, pos, pack)
        };
        let v = (dx * dx + dy * dy).sqrt();
        let o = if self.coupling > 1 {
            self.pack_radius()
        } else {
            // Alone, a rover spends what it has: a slow step leaves room for a wider radius.
            ((self.budget(Species::Rover, obs[DENSITY_OBS_DIM - 1]) - 0.3 * v) / 0.5)
                .clamp(3.0, 10.0)
        };
        act.copy_from_slice(&[dx, dy, o]);
        mem.radius = o;
        mem.pos = self.walls().moved(mem.pos, dx, dy);
    }

    /// The sweep: each rover (or pack) circles the cover point of its station on its own ring,
    /// the rings of a disc's rovers spread over its radius, and moves one ring out after
    /// each full turn; POIs outside every disc would not be captured anyway.
    fn orbit(&self, plan: &Plan, mem: &mut Memory, pos: [f32; 2], unit: usize) -> (f32, f32) {
        let units = if self.coupling > 1 {
            plan.packs
        } else {
            plan.rovers
        };
        let discs = plan.discs.len().max(1);
        let disc = unit % discs;
        let centre = plan.discs[disc];
        let in_disc = (units + discs - 1 - disc) / discs;
        let ring_width = SETTLED_RADIUS / in_disc.max(1) as f32;
        if mem.ring == 0.0 {
            mem.ring = ((unit / discs) as f32 + 0.5) * ring_width;
        }
        let rel = [pos[0] - centre[0], pos[1] - centre[1]];
        let r = (rel[0] * rel[0] + rel[1] * rel[1]).sqrt();
        let angle = rel[1].atan2(rel[0]);
        let sense = if (unit / discs).is_multiple_of(2) {
            1.0
        } else {
            -1.0
        };
        if (r - mem.ring).abs() < FULL {
            if let Some(last) = mem.last_angle {
                let mut turn = (angle - last) * sense;
                if turn < -std::f32::consts::PI {
                    turn += std::f32::consts::TAU;
                } else if turn > std::f32::consts::PI {
                    turn -= std::f32::consts::TAU;
                }
                mem.turned += turn.max(0.0);
            }
            mem.last_angle = Some(angle);
            if mem.turned >= std::f32::consts::TAU {
                mem.turned = 0.0;
                // One sensing diameter out: a lone rover on a disc then sweeps it all.
                mem.ring += ring_width.min(2.0 * self.pack_radius());
                if mem.ring > SETTLED_RADIUS {
                    mem.ring -= SETTLED_RADIUS;
                }
            }
        } else {
            mem.last_angle = None;
        }
        let step = FULL * std::f32::consts::SQRT_2 / mem.ring.max(1.0);
        let next = angle + sense * step.min(1.0);
        let goal = [
            (centre[0] + mem.ring * next.cos()).clamp(0.0, self.width),
            (centre[1] + mem.ring * next.sin()).clamp(0.0, self.height),
        ];
        let (dx, dy) = toward(pos, goal);
        // Keep full speed on the ring: the goal is one step away along it.
        step_towards([dx, dy], FULL)
    }

    fn meeting_point(&self, plan: &Plan, pack: usize) -> [f32; 2] {
        let angle = pack_angle(pack, plan.packs);
        let c = self.centre();
        [
            c[0] + MEETING_DISTANCE * angle.cos(),
            c[1] + MEETING_DISTANCE * angle.sin(),
        ]
    }

    /// (quadrant, channel, density) of each POI channel, with the cells that hold a POI already
    /// served zeroed: its signal would pull the rover back.
    fn sensed(&self, obs: &[f32], mem: &Memory) -> [(usize, usize, f32); 4 * PoiKind::COUNT] {
        let mut rho: [[f32; PoiKind::COUNT]; 4] = std::array::from_fn(|q| {
            std::array::from_fn(|c| obs[q * DENSITY_CHANNELS + PoiKind::ALL[c].channel()])
        });
        for k in &mem.known {
            let (dx, dy) = (k.pos[0] - mem.pos[0], k.pos[1] - mem.pos[1]);
            if (dx * dx + dy * dy).sqrt() <= mem.radius + 1.5 {
                // Within a unit of an axis the estimate may sit in the neighbouring quadrant.
                for sx in [dx, if dx.abs() < 1.0 { -dx } else { dx }] {
                    for sy in [dy, if dy.abs() < 1.0 { -dy } else { dy }] {
                        rho[quadrant(sx, sy)][k.channel] = 0.0;
                    }
                }
            }
        }
        const N: usize = PoiKind::COUNT;
        std::array::from_fn(|i| (i / N, i % N, rho[i / N][i % N]))
    }

    fn comms(&self, obs: &[f32], mem: &mut Memory, act: &mut [f32]) {
        let pos = self.position(obs, DENSITY_OBS_DIM, mem);
        mem.pos = pos;
        let plan = &self.plans[mem.episode];
        let target = plan.covers[mem.slot];
        // The action of state t makes state t + 1: settled by the scheduled state.
        if mem.settled || dist(pos, target) <= ON_TARGET || self.t + 1 >= plan.ready[mem.slot] {
            mem.settled = true;
            act.copy_from_slice(&[0.0, 0.0, 1.0]);
            return;
        }
        let (dx, dy) = toward(pos, target);
        act.copy_from_slice(&[dx, dy, 0.0]);
        mem.pos = self.walls().moved(mem.pos, dx, dy);
    }

    /// Lanes two planned footprints (half-width 5 dz) apart, and when there are more drones
    /// than lanes, two a lane going opposite ways: drone `slot`'s lane height and direction.
    fn lane(&self, slot: usize, drones: usize) -> (f32, f32) {
        let per_step = match self.start_energy[Species::Drone] {
            Some(e0) => e0 / self.steps.max(1) as f32,
            None => f32::INFINITY,
        };
        let planned = ((per_step - 0.3 * FULL * std::f32::consts::SQRT_2) / 0.4).clamp(1.0, 3.0);
        let lanes = ((self.height / (10.0 * planned)).ceil() as usize).clamp(1, drones.max(1));
        let y = ((slot % lanes) as f32 + 0.5) * self.height / lanes as f32;
        (
            y,
            if (slot / lanes).is_multiple_of(2) {
                1.0
            } else {
                -1.0
            },
        )
    }

    fn drone(&self, obs: &[f32], mem: &mut Memory, act: &mut [f32], lane_y: f32) {
        let pos = self.position(obs, DRONE_OBS_DIM, mem);
        mem.pos = pos;
        let budget = self.budget(Species::Drone, obs[DRONE_OBS_DIM - 1]);
        let y = lane_y;
        let mut h = mem.heading;
        self.walls().bounce(pos, &mut h);
        mem.heading = h;
        let dy = (y - pos[1]).clamp(-FULL, FULL);
        let (dx, dy) = (h[0].signum() * FULL, dy);
        let v = (dx * dx + dy * dy).sqrt();
        let dz = ((budget - 0.3 * v) / 0.4).clamp(1.0, 3.0);
        act.copy_from_slice(&[dx, dy, dz]);
        mem.pos = self.walls().moved(mem.pos, dx, dy);
    }
}

/// The centres of a near-square grid of `n` cells over a `width` x `height` world, row by row
/// from low y, each row from low x (the last row holds what is left, spread over its width):
/// the cover points of `n` stations, one a station, that the team plan gives slot k of n.
pub fn cover_cells(n: usize, width: f32, height: f32) -> Vec<[f32; 2]> {
    if n == 0 {
        return Vec::new();
    }
    let rows = ((n as f32 * height / width).sqrt().round() as usize).clamp(1, n);
    let cols = n.div_ceil(rows);
    let mut points = Vec::with_capacity(n);
    for r in 0..rows {
        let in_row = cols.min(n - points.len());
        let y = (r as f32 + 0.5) * height / rows as f32;
        for c in 0..in_row {
            points.push([(c as f32 + 0.5) * width / in_row as f32, y]);
        }
    }
    points
}

fn dist(a: [f32; 2], b: [f32; 2]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

fn pack_angle(pack: usize, packs: usize) -> f32 {
    std::f32::consts::TAU * (pack as f32 + 0.5) / packs.max(1) as f32
}

/// The move that reaches `target` this step, or goes straight for it at full speed.
fn toward(pos: [f32; 2], target: [f32; 2]) -> (f32, f32) {
    let d = [target[0] - pos[0], target[1] - pos[1]];
    let m = d[0].abs().max(d[1].abs());
    if m <= FULL {
        (d[0], d[1])
    } else {
        (d[0] / m * FULL, d[1] / m * FULL)
    }
}

/// Where a POI lies that was `probe.distance` from `probe.pos` in `probe.quadrant` and is `d`
/// from `pos` in `q`: the intersection of the two circles on the side the quadrants agree on.
fn locate(probe: Probe, pos: [f32; 2], d: f32, q: usize) -> Option<[f32; 2]> {
    crate::locate_poi(probe.pos, probe.distance, probe.quadrant, pos, d, q)
}

impl TeamPolicy for GreedyTeam {
    fn reset(&mut self, batch: &EnvBatch) {
        self.t = 0;
        let centre = self.centre();
        self.plans = (0..batch.episodes())
            .map(|e| {
                let team = batch.team(e);
                let covers = self.cover_points(team.comms);
                // Stations settle on a schedule the whole team knows: by the time a station
                // starting at the centre reaches its point at full speed, wherever it stands
                // then (a few units short when it started far out). Waiting for the last
                // station to arrive would cost the rovers more than the cover it adds.
                let ready = covers
                    .iter()
                    .map(|c| {
                        let m = (c[0] - centre[0]).abs().max((c[1] - centre[1]).abs());
                        (m / FULL).ceil() as u32 + 1
                    })
                    .collect();
                let discs = if covers.is_empty() {
                    self.cover_points(4)
                } else {
                    covers.clone()
                };
                Plan {
                    covers,
                    ready,
                    packs: (team.rovers / self.coupling).max(1),
                    rovers: team.rovers,
                    discs,
                }
            })
            .collect();
        for s in Species::ALL {
            let mut memory = Vec::with_capacity(batch.agent_count(s));
            for e in 0..batch.episodes() {
                let n = batch.range(s, e).len();
                for slot in 0..n {
                    let heading = match s {
                        Species::Drone => [self.lane(slot, n).1, 0.0],
                        Species::Rover | Species::Comms => [0.0, 0.0],
                    };
                    memory.push(Memory {
                        episode: e,
                        slot,
                        heading,
                        pos: centre,
                        radius: self.initial_radius,
                        ..Default::default()
                    });
                }
            }
            self.memory[s] = memory;
        }
    }

    fn act(&mut self, batch: &EnvBatch, out: &StepOutput, actions: &mut PerSpecies<Vec<f32>>) {
        for s in Species::ALL {
            let dim = batch.obs_dim(s);
            let mut memory = std::mem::take(&mut self.memory[s]);
            for (i, mem) in memory.iter_mut().enumerate() {
                let obs = &out.obs[s][i * dim..(i + 1) * dim];
                let act = &mut actions[s][i * ACTION_DIM..(i + 1) * ACTION_DIM];
                if obs.iter().all(|&v| v == 0.0) {
                    // Inactive: it senses nothing, and nothing it does matters.
                    act.fill(0.0);
                    continue;
                }
                match s {
                    Species::Rover => self.rover(obs, mem, act),
                    Species::Drone => {
                        let (y, _) = self.lane(mem.slot, batch.team(mem.episode).drones);
                        self.drone(obs, mem, act, y)
                    }
                    Species::Comms => self.comms(obs, mem, act),
                }
            }
            self.memory[s] = memory;
        }
        self.t += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scripted::run_episodes;

    fn probe(pos: [f32; 2], poi: [f32; 2]) -> Probe {
        Probe {
            pos,
            distance: dist(pos, poi),
            quadrant: quadrant(poi[0] - pos[0], poi[1] - pos[1]),
            channel: 0,
            t: 0,
        }
    }

    #[test]
    fn a_poi_is_located_from_two_distances_and_the_quadrants() {
        // By hand: from (10, 10) the POI at (12, 13) is sqrt(13) away in NE; after a sidestep
        // of 1.5 east, from (11.5, 10), sqrt(0.25 + 9) away, still NE. The mirror image
        // (12, 7) gives the same two distances and lies SE.
        let poi = [12.0, 13.0];
        let p1 = [11.5, 10.0];
        let found = locate(probe([10.0, 10.0], poi), p1, dist(p1, poi), 0).unwrap();
        assert!(dist(found, poi) < 1e-4, "{found:?}");
        // The same POI seen from the south-west side of the line of the step.
        let poi = [8.0, 6.0];
        let p1 = [8.5, 10.0];
        let found = locate(probe([10.0, 10.0], poi), p1, dist(p1, poi), 2).unwrap();
        assert!(dist(found, poi) < 1e-4, "{found:?}");
        // Circles that do not meet (two POIs summed into one density) locate nothing.
        assert!(locate(probe([10.0, 10.0], [12.0, 13.0]), p1, 9.0, 0).is_none());
    }

    #[test]
    fn stations_settle_on_distinct_cover_points_on_the_known_schedule() {
        let scenario = Scenario::load("loose").unwrap();
        let team = GreedyTeam::new(&scenario);
        // Four stations on a 50 x 50 world: the centres of a 2 x 2 grid, each 12.5 units per
        // axis from the centre, reached at 2 units per axis a step: settled by state 7 + 1.
        assert_eq!(
            team.cover_points(4),
            vec![[12.5, 12.5], [37.5, 12.5], [12.5, 37.5], [37.5, 37.5]]
        );
        assert_eq!(team.cover_points(1), vec![[25.0, 25.0]]);
        // Three: two rows would leave one in the second; one row of three is squarer.
        assert_eq!(team.cover_points(3).len(), 3);
        let mut batch = EnvBatch::uniform(&scenario, scenario.team, 3).unwrap();
        let mut greedy = GreedyTeam::new(&scenario);
        let mut seen = Vec::new();
        run_episodes(&mut batch, &mut greedy, &[11, 12, 13], |b| {
            if b.t() == 8 {
                seen = (0..3).map(|e| b.snapshot(e, e as u32)).collect();
            }
        })
        .unwrap();
        assert_eq!(greedy.plans[0].ready, vec![8; 4]);
        for state in &seen {
            let comms: Vec<_> = state
                .agents
                .iter()
                .filter(|a| a.species == Species::Comms)
                .collect();
            for (a, c) in comms.iter().zip(team.cover_points(4)) {
                assert!(a.settled, "{a:?}");
                // A station that started in the far corner of the start square settles short.
                assert!(dist([a.x, a.y], c) <= 5.0, "{a:?} against {c:?}");
            }
        }
    }

    #[test]
    fn rovers_travel_in_packs_of_the_coupling() {
        let scenario = Scenario::load("tight-3").unwrap();
        let mut batch = EnvBatch::uniform(&scenario, scenario.team, 2).unwrap();
        let mut greedy = GreedyTeam::new(&scenario);
        let mut states = Vec::new();
        run_episodes(&mut batch, &mut greedy, &[21, 22], |b| {
            if b.t() == 20 {
                states = (0..2).map(|e| b.snapshot(e, e as u32)).collect();
            }
        })
        .unwrap();
        // 12 rovers, c = 3: four packs, rover i in pack i % 4, each pack on one spot (up to
        // the few thousandths by which they met: they read positions to 1/256 unit).
        assert_eq!(greedy.plans[0].packs, 4);
        for state in &states {
            let rovers: Vec<_> = state
                .agents
                .iter()
                .filter(|a| a.species == Species::Rover)
                .collect();
            for pack in 0..4 {
                let members: Vec<_> = rovers.iter().skip(pack).step_by(4).collect();
                assert_eq!(members.len(), 3);
                for m in &members[1..] {
                    assert!(
                        dist([m.x, m.y], [members[0].x, members[0].y]) < 0.05,
                        "pack {pack}: {members:?}"
                    );
                }
            }
        }
    }
}
