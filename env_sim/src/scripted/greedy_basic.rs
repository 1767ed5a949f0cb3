use super::{QUADRANT_DIR, TeamPolicy, Walls, step_towards};
use crate::batch::{EnvBatch, StepOutput};
use crate::poi::PoiKind;
use crate::scenario::Scenario;
use crate::species::{
    ACTION_DIM, DENSITY_CHANNELS, DENSITY_OBS_DIM, DRONE_OBS_DIM, PerSpecies, Species,
};

/// Each agent acts on its own observation vector and on what it remembers of earlier ones.
///
/// It knows the rules of the game (world size, episode length, start energies, energy costs), as
/// a trained policy implicitly does, but nothing of the world beyond its sensors: rovers home in
/// on the quadrant with the most POI value sensed and sweep when they sense none, comms spread
/// out and settle, drones sweep at the height their energy allows.
pub struct GreedyBasicTeam {
    width: f32,
    height: f32,
    steps: u32,
    observe_position: bool,
    start_energy: PerSpecies<Option<f32>>,
    memory: PerSpecies<Vec<Memory>>,
    t: u32,
}

#[derive(Clone, Debug, Default)]
struct Memory {
    heading: [f32; 2],
    /// Where the agent believes it is: read from the observation when it holds the position,
    /// dead-reckoned from its own moves otherwise.
    pos: [f32; 2],
    last_quadrant: Option<usize>,
    /// How often the homed-on quadrant flipped: the rover keeps passing over its POI.
    reversals: u32,
    /// Steps of sweeping left before homing again, after having served a POI.
    explore_left: u32,
    settle: bool,
}

/// Speed per axis of a full diagonal step.
const FULL: f32 = 2.0;
/// A rover that passed over its POI this often moves on.
const REVERSALS_TO_LEAVE: u32 = 3;
const EXPLORE_AFTER_LEAVING: u32 = 8;
/// Comms settle this far out from the world centre (as a fraction of the shorter side)...
const COMMS_SETTLE_RADIUS_FRAC: f32 = 0.3;
/// ...or after this many steps, whichever comes first.
const COMMS_SETTLE_AFTER: u32 = 12;

impl GreedyBasicTeam {
    pub fn new(scenario: &Scenario) -> Self {
        GreedyBasicTeam {
            width: scenario.world.width,
            height: scenario.world.height,
            steps: scenario.steps,
            observe_position: scenario.observe_position,
            start_energy: PerSpecies::from_fn(|s| scenario.start_energy(s)),
            memory: PerSpecies::default(),
            t: 0,
        }
    }

    fn walls(&self) -> Walls {
        Walls {
            width: self.width,
            height: self.height,
        }
    }

    fn position(&self, obs: &[f32], base: usize, mem: &Memory) -> [f32; 2] {
        if self.observe_position {
            [obs[base] * self.width, obs[base + 1] * self.height]
        } else {
            mem.pos
        }
    }

    /// Energy that may be spent per remaining step to last the episode.
    fn budget(&self, s: Species, energy_fraction: f32) -> f32 {
        match self.start_energy[s] {
            Some(e0) => e0 * energy_fraction / (self.steps.saturating_sub(self.t)).max(1) as f32,
            None => f32::INFINITY,
        }
    }

    fn rover(&self, obs: &[f32], mem: &mut Memory, act: &mut [f32]) {
        let pos = self.position(obs, DENSITY_OBS_DIM, mem);
        mem.pos = pos;
        let value: [f32; 4] = std::array::from_fn(|q| {
            PoiKind::ALL
                .iter()
                .map(|k| obs[q * DENSITY_CHANNELS + k.channel()])
                .sum()
        });
        let best = (0..4)
            .max_by(|&a, &b| value[a].total_cmp(&value[b]))
            .unwrap();
        let (dir, speed) = if mem.explore_left == 0 && value[best] > 0.0 {
            if mem.last_quadrant.is_some_and(|q| q != best) {
                mem.reversals += 1;
            }
            mem.last_quadrant = Some(best);
            if mem.reversals >= REVERSALS_TO_LEAVE {
                mem.reversals = 0;
                mem.last_quadrant = None;
                mem.explore_left = EXPLORE_AFTER_LEAVING;
                mem.heading = [-QUADRANT_DIR[best][0], -QUADRANT_DIR[best][1]];
                (mem.heading, FULL)
            } else {
                // Slow down once the POI has been passed over, to settle on it.
                (
                    QUADRANT_DIR[best],
                    if mem.reversals > 0 { FULL / 2.0 } else { FULL },
                )
            }
        } else {
            mem.explore_left = mem.explore_left.saturating_sub(1);
            mem.last_quadrant = None;
            let mut h = mem.heading;
            self.walls().bounce(pos, &mut h);
            mem.heading = h;
            (h, FULL)
        };
        let (dx, dy) = step_towards(dir, speed);
        let v = (dx * dx + dy * dy).sqrt();
        let o = ((self.budget(Species::Rover, obs[DENSITY_OBS_DIM - 1]) - 0.3 * v) / 0.5)
            .clamp(3.0, 10.0);
        act.copy_from_slice(&[dx, dy, o]);
        mem.pos = self.walls().moved(mem.pos, dx, dy);
    }

    fn comms(&self, obs: &[f32], mem: &mut Memory, act: &mut [f32]) {
        let pos = self.position(obs, DENSITY_OBS_DIM, mem);
        mem.pos = pos;
        let (cx, cy) = (self.width / 2.0, self.height / 2.0);
        let out = ((pos[0] - cx).powi(2) + (pos[1] - cy).powi(2)).sqrt();
        if mem.settle
            || out >= COMMS_SETTLE_RADIUS_FRAC * self.width.min(self.height)
            || self.t >= COMMS_SETTLE_AFTER
        {
            mem.settle = true;
            act.copy_from_slice(&[0.0, 0.0, 1.0]);
            return;
        }
        // Outwards, pushed away from the other stations it senses.
        let mut dir = mem.heading;
        for (q, d) in QUADRANT_DIR.iter().enumerate() {
            let density = obs[q * DENSITY_CHANNELS + Species::Comms.index()];
            dir[0] -= density * d[0];
            dir[1] -= density * d[1];
        }
        self.walls().bounce(pos, &mut dir);
        let (dx, dy) = step_towards(dir, FULL);
        act.copy_from_slice(&[dx, dy, 0.0]);
        mem.pos = self.walls().moved(mem.pos, dx, dy);
    }

    fn drone(&self, obs: &[f32], mem: &mut Memory, act: &mut [f32]) {
        let pos = self.position(obs, DRONE_OBS_DIM, mem);
        mem.pos = pos;
        let mut h = mem.heading;
        self.walls().bounce(pos, &mut h);
        mem.heading = h;
        let (dx, dy) = step_towards(h, FULL);
        let v = (dx * dx + dy * dy).sqrt();
        let dz =
            ((self.budget(Species::Drone, obs[DRONE_OBS_DIM - 1]) - 0.3 * v) / 0.4).clamp(1.0, 3.0);
        act.copy_from_slice(&[dx, dy, dz]);
        mem.pos = self.walls().moved(mem.pos, dx, dy);
    }
}

impl TeamPolicy for GreedyBasicTeam {
    fn reset(&mut self, batch: &EnvBatch) {
        self.t = 0;
        let centre = [self.width / 2.0, self.height / 2.0];
        for s in Species::ALL {
            self.memory[s] = (0..batch.agent_count(s))
                .map(|i| {
                    // Distinct directions (golden angle) until the first observation tells the
                    // agent where it stands; then it heads away from the centre the team starts
                    // around, so the sweep spreads the team out. Without a position in the
                    // observation it assumes it starts at the centre.
                    let angle = i as f32 * 2.399_963;
                    Memory {
                        heading: [angle.cos(), angle.sin()],
                        pos: centre,
                        ..Default::default()
                    }
                })
                .collect();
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
                if self.t == 0 && self.observe_position {
                    let p = self.position(obs, dim - 2, mem);
                    let away = [p[0] - self.width / 2.0, p[1] - self.height / 2.0];
                    if away[0].abs().max(away[1].abs()) > 1e-3 {
                        mem.heading = away;
                    }
                }
                match s {
                    Species::Rover => self.rover(obs, mem, act),
                    Species::Drone => self.drone(obs, mem, act),
                    Species::Comms => self.comms(obs, mem, act),
                }
            }
            self.memory[s] = memory;
        }
        self.t += 1;
    }
}
