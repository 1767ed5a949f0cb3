use super::TeamPolicy;
use crate::batch::{EnvBatch, StepOutput};
use crate::species::{ACTION_DIM, COMMS_SETTLED_RADIUS, PerSpecies, Species};

/// Knows the whole world (every POI, detected or not, and every agent) and plans each step:
/// rovers are assigned to distinct POIs ranked by value gained per step of travel (as many rovers
/// as the coupling asks), comms settle where they cover the most POI value, drones fly to the
/// low-power POIs not yet detected.
pub struct OracleTeam {
    comms_target: Vec<[f32; 2]>,
    /// Scratch: which POIs are taken this step, and which rovers are free.
    poi_taken: Vec<bool>,
    rover_free: Vec<bool>,
    near: Vec<(f32, usize)>,
}

/// Diagonal speed: the distance covered by one full step.
const SPEED: f32 = 2.0 * std::f32::consts::SQRT_2;
/// Comms aim to cover POIs with a little margin inside their settled radius.
const COVER_MARGIN: f32 = 1.0;
/// Spacing of the candidate settling points.
const GRID: f32 = 2.5;

impl OracleTeam {
    pub fn new() -> Self {
        OracleTeam {
            comms_target: Vec::new(),
            poi_taken: Vec::new(),
            rover_free: Vec::new(),
            near: Vec::new(),
        }
    }

    fn plan_comms(&mut self, batch: &EnvBatch) {
        let sc = batch.scenario();
        let (w, h) = (sc.world.width, sc.world.height);
        let comms = batch.agents(Species::Comms);
        let pois = batch.pois();
        let reach = (COMMS_SETTLED_RADIUS - COVER_MARGIN).powi(2);
        self.comms_target = vec![[0.0, 0.0]; batch.agent_count(Species::Comms)];
        for e in 0..batch.episodes() {
            let pr = batch.poi_range(e);
            let mut covered = vec![false; pr.len()];
            let mut free: Vec<usize> = batch.range(Species::Comms, e).collect();
            while !free.is_empty() {
                // The settling point that covers the most value not yet covered...
                let mut best = (0.0f32, [w / 2.0, h / 2.0]);
                let (nx, ny) = ((w / GRID) as usize, (h / GRID) as usize);
                for gx in 0..=nx {
                    for gy in 0..=ny {
                        let c = [gx as f32 * GRID, gy as f32 * GRID];
                        let gain: f32 = pr
                            .clone()
                            .filter(|&k| !covered[k - pr.start])
                            .filter(|&k| {
                                (pois.x[k] - c[0]).powi(2) + (pois.y[k] - c[1]).powi(2) <= reach
                            })
                            .map(|k| pois.spec[k - pr.start].base_value)
                            .sum();
                        if gain > best.0 {
                            best = (gain, c);
                        }
                    }
                }
                let target = best.1;
                for k in pr.clone() {
                    if (pois.x[k] - target[0]).powi(2) + (pois.y[k] - target[1]).powi(2) <= reach {
                        covered[k - pr.start] = true;
                    }
                }
                // ...goes to the nearest free station.
                let (idx, &j) = free
                    .iter()
                    .enumerate()
                    .min_by(|a, b| {
                        let da = (comms.x[*a.1] - target[0]).powi(2)
                            + (comms.y[*a.1] - target[1]).powi(2);
                        let db = (comms.x[*b.1] - target[0]).powi(2)
                            + (comms.y[*b.1] - target[1]).powi(2);
                        da.total_cmp(&db)
                    })
                    .unwrap();
                self.comms_target[j] = target;
                free.swap_remove(idx);
            }
        }
    }

    fn rovers(&mut self, batch: &EnvBatch, e: usize, actions: &mut [f32]) {
        let rovers = batch.agents(Species::Rover);
        let pois = batch.pois();
        let t = batch.t() as f32;
        let rr = batch.range(Species::Rover, e);
        let pr = batch.poi_range(e);
        self.rover_free.clear();
        self.rover_free.extend(rr.clone().map(|i| rovers.active[i]));
        self.poi_taken.clear();
        self.poi_taken.extend(pr.clone().map(|k| {
            // A POI is done once its best score is as high as a visit could still make it.
            pois.value[k] <= 0.0 || pois.best[k] >= 0.95 * pois.value[k]
        }));
        for i in rr.clone() {
            actions[i * ACTION_DIM..(i + 1) * ACTION_DIM].copy_from_slice(&[0.0, 0.0, 3.0]);
        }
        loop {
            let mut best: Option<(f32, usize)> = None;
            for k in pr.clone() {
                let kl = k - pr.start;
                if self.poi_taken[kl] {
                    continue;
                }
                let c = pois.spec[kl].coupling as usize;
                let steps = match self.closest_free(batch, e, k, c) {
                    Some(s) => s,
                    None => continue,
                };
                let spec = &pois.spec[kl];
                let value = spec.value_at(t + steps);
                let gain = value / (steps + 1.0);
                if gain > 0.0 && best.is_none_or(|(g, _)| gain > g) {
                    best = Some((gain, k));
                }
            }
            let Some((_, k)) = best else { break };
            let kl = k - pr.start;
            let c = pois.spec[kl].coupling as usize;
            self.closest_free(batch, e, k, c);
            self.poi_taken[kl] = true;
            for n in 0..c {
                let i = self.near[n].1;
                self.rover_free[i - rr.start] = false;
                let dx = (pois.x[k] - rovers.x[i]).clamp(-2.0, 2.0);
                let dy = (pois.y[k] - rovers.y[i]).clamp(-2.0, 2.0);
                actions[i * ACTION_DIM..(i + 1) * ACTION_DIM].copy_from_slice(&[dx, dy, 3.0]);
            }
        }
    }

    /// Fills `self.near` with the free rovers sorted by distance to POI `k`; returns the steps the
    /// `c`-th closest needs to arrive, or None when fewer than `c` are free.
    fn closest_free(&mut self, batch: &EnvBatch, e: usize, k: usize, c: usize) -> Option<f32> {
        let rovers = batch.agents(Species::Rover);
        let pois = batch.pois();
        let rr = batch.range(Species::Rover, e);
        self.near.clear();
        for i in rr.clone() {
            if self.rover_free[i - rr.start] {
                let d =
                    ((pois.x[k] - rovers.x[i]).powi(2) + (pois.y[k] - rovers.y[i]).powi(2)).sqrt();
                self.near.push((d, i));
            }
        }
        if self.near.len() < c {
            return None;
        }
        self.near
            .sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        Some((self.near[c - 1].0 / SPEED).ceil())
    }

    fn drones(&self, batch: &EnvBatch, e: usize, actions: &mut [f32]) {
        let drones = batch.agents(Species::Drone);
        let pois = batch.pois();
        let sc = batch.scenario();
        let dr = batch.range(Species::Drone, e);
        let pr = batch.poi_range(e);
        let steps_left = (sc.steps - batch.t()).max(1) as f32;
        let mut targets: Vec<usize> = pr
            .clone()
            .filter(|&k| pois.spec[k - pr.start].hidden(pois.detected[k]))
            .collect();
        for i in dr {
            let act = &mut actions[i * ACTION_DIM..(i + 1) * ACTION_DIM];
            act.copy_from_slice(&[0.0, 0.0, 1.0]);
            if !drones.active[i] || targets.is_empty() {
                continue;
            }
            let (ti, &k) = targets
                .iter()
                .enumerate()
                .min_by(|a, b| {
                    let da =
                        (pois.x[*a.1] - drones.x[i]).powi(2) + (pois.y[*a.1] - drones.y[i]).powi(2);
                    let db =
                        (pois.x[*b.1] - drones.x[i]).powi(2) + (pois.y[*b.1] - drones.y[i]).powi(2);
                    da.total_cmp(&db)
                })
                .unwrap();
            targets.swap_remove(ti);
            let dx = (pois.x[k] - drones.x[i]).clamp(-2.0, 2.0);
            let dy = (pois.y[k] - drones.y[i]).clamp(-2.0, 2.0);
            let v = (dx * dx + dy * dy).sqrt();
            let dz = match sc.start_energy(Species::Drone) {
                Some(_) => ((drones.energy[i] / steps_left - 0.3 * v) / 0.4).clamp(1.0, 3.0),
                None => 3.0,
            };
            act.copy_from_slice(&[dx, dy, dz]);
        }
    }
}

impl Default for OracleTeam {
    fn default() -> Self {
        Self::new()
    }
}

impl TeamPolicy for OracleTeam {
    fn reset(&mut self, batch: &EnvBatch) {
        self.plan_comms(batch);
    }

    fn act(&mut self, batch: &EnvBatch, _out: &StepOutput, actions: &mut PerSpecies<Vec<f32>>) {
        let comms = batch.agents(Species::Comms);
        for (i, target) in self.comms_target.iter().enumerate() {
            let dx = (target[0] - comms.x[i]).clamp(-2.0, 2.0);
            let dy = (target[1] - comms.y[i]).clamp(-2.0, 2.0);
            let arrived = dx.abs() < 1e-3 && dy.abs() < 1e-3;
            let settle = if arrived { 1.0 } else { 0.0 };
            actions[Species::Comms][i * ACTION_DIM..(i + 1) * ACTION_DIM]
                .copy_from_slice(&[dx, dy, settle]);
        }
        for e in 0..batch.episodes() {
            self.rovers(batch, e, &mut actions[Species::Rover]);
            self.drones(batch, e, &mut actions[Species::Drone]);
        }
    }
}
