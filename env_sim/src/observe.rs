//! What the agents sense, step (c) of a step: the rover and comms quadrant densities (eq. 4, 5)
//! and the drone camera grid, written into [`StepOutput::obs`].
//!
//! Split from `batch.rs` so that the sensors read as one piece, apart from the dynamics that move
//! the agents and the scoring that judges the state. The squared agent-POI distances are computed
//! here once per state (`EnvBatch::fill_poi_d2`) and shared by the sensors, the dense reward
//! (`reward.rs`) and the scoring (`score.rs`).

use crate::batch::{EnvBatch, StepOutput};
use crate::species::*;

/// Quadrant of a relative position: NE, NW, SW, SE = 0..4. A point on an axis belongs to the
/// quadrant counter-clockwise of it; the origin to NE.
#[inline]
pub fn quadrant(dx: f32, dy: f32) -> usize {
    // Branch-free: the quadrant of a sensed entity is unpredictable, a mispredicted branch per
    // sensed entity was a fifth of the step time. Upper half: dy > 0, or the +x axis and the
    // origin; there NE unless strictly west or on the +y axis. Lower half: SW when strictly west.
    let upper = (dy > 0.0) | ((dy == 0.0) & (dx >= 0.0));
    let east_upper = (dx > 0.0) | ((dx == 0.0) & (dy == 0.0));
    let west_lower = dx < 0.0;
    if upper {
        1 - east_upper as usize
    } else {
        3 - west_lower as usize
    }
}

impl EnvBatch {
    pub(crate) fn fill_poi_d2(&self, e: usize, d2: &mut PerSpecies<Vec<f32>>) {
        let n = self.n_pois;
        let pr = self.poi_range(e);
        let (px, py) = (&self.pois.x[pr.clone()], &self.pois.y[pr]);
        for s in Species::ALL {
            let a = &self.agents[s];
            let r = self.range(s, e);
            for (row, i) in d2[s].chunks_exact_mut(n).zip(r) {
                let (x, y) = (a.x[i], a.y[i]);
                for ((d, &qx), &qy) in row.iter_mut().zip(px).zip(py) {
                    let dx = qx - x;
                    let dy = qy - y;
                    *d = dx * dx + dy * dy;
                }
            }
        }
    }

    pub(crate) fn observe_episode(
        &self,
        e: usize,
        d2: &PerSpecies<Vec<f32>>,
        out: &mut StepOutput,
    ) {
        let n = self.n_pois;
        for s in Species::ALL {
            let dim = self.obs_dim(s);
            let r = self.range(s, e);
            for i in r.clone() {
                let row = &d2[s][(i - r.start) * n..(i - r.start + 1) * n];
                let obs = &mut out.obs[s][i * dim..(i + 1) * dim];
                match s {
                    Species::Drone => self.drone_obs(i, e, obs),
                    _ => self.density_obs(s, i, e, row, obs),
                }
                out.reward[s][i] = self.dense_reward(s, i, e, row);
            }
        }
    }

    /// Rover and comms sensors: quadrant densities (eq. 4, 5), energy, own position.
    fn density_obs(&self, s: Species, i: usize, e: usize, poi_d2: &[f32], out: &mut [f32]) {
        out.fill(0.0);
        let me = &self.agents[s];
        if !me.active[i] {
            return;
        }
        let (x, y, r) = (me.x[i], me.y[i], me.radius[i]);
        let r2 = r * r;
        let cells: &mut [f32; DENSITY_OBS_DIM - 1] =
            (&mut out[..DENSITY_OBS_DIM - 1]).try_into().unwrap();
        for (ch, other) in Species::ALL.into_iter().enumerate() {
            let a = &self.agents[other];
            let range = self.range(other, e);
            let me_here = if other == s {
                i - range.start
            } else {
                usize::MAX
            };
            let (xs, ys, active) = (&a.x[range.clone()], &a.y[range.clone()], &a.active[range]);
            for (j, ((&ax, &ay), &on)) in xs.iter().zip(ys).zip(active).enumerate() {
                let dx = ax - x;
                let dy = ay - y;
                let d2 = dx * dx + dy * dy;
                if d2 <= r2 && on && j != me_here {
                    cells[quadrant(dx, dy) * DENSITY_CHANNELS + ch] += 1.0 / d2.sqrt().max(1.0);
                }
            }
        }
        let pr = self.poi_range(e);
        let pois = &self.pois;
        let visible = &pois.ground_value[pr.clone()];
        for (k, (&d2, &v)) in poi_d2.iter().zip(visible).enumerate() {
            if d2 <= r2 && v >= 0.0 {
                let dx = pois.x[pr.start + k] - x;
                let dy = pois.y[pr.start + k] - y;
                cells[quadrant(dx, dy) * DENSITY_CHANNELS + self.poi_channel[k]] +=
                    v / d2.sqrt().max(1.0);
            }
        }
        out[DENSITY_OBS_DIM - 1] = self.energy_fraction(s, i);
        if self.p.observe_position {
            out[DENSITY_OBS_DIM] = x / self.p.width;
            out[DENSITY_OBS_DIM + 1] = y / self.p.height;
        }
    }

    /// Drone camera: per-channel counts on the 15 x 15 grid, inside the footprint only.
    fn drone_obs(&self, i: usize, e: usize, out: &mut [f32]) {
        out.fill(0.0);
        let me = &self.agents[Species::Drone];
        if !me.active[i] {
            return;
        }
        let (x, y, h) = (me.x[i], me.y[i], me.radius[i]);
        let cells = DRONE_GRID * DRONE_GRID;
        let mut put = |ch: usize, dx: f32, dy: f32| {
            if dx.abs() <= h && dy.abs() <= h {
                let col = (((dx + DRONE_GRID_HALF) / DRONE_CELL) as usize).min(DRONE_GRID - 1);
                let row = (((dy + DRONE_GRID_HALF) / DRONE_CELL) as usize).min(DRONE_GRID - 1);
                out[ch * cells + row * DRONE_GRID + col] += 1.0;
            }
        };
        // Channel order: rovers, POIs, comms, drones.
        for (ch, s) in [
            (0, Species::Rover),
            (2, Species::Comms),
            (3, Species::Drone),
        ] {
            let a = &self.agents[s];
            for j in self.range(s, e) {
                if (s == Species::Drone && j == i) || !a.active[j] {
                    continue;
                }
                put(ch, a.x[j] - x, a.y[j] - y);
            }
        }
        for k in self.poi_range(e) {
            put(1, self.pois.x[k] - x, self.pois.y[k] - y);
        }
        out[cells * DRONE_CHANNELS] = self.energy_fraction(Species::Drone, i);
        if self.p.observe_position {
            out[cells * DRONE_CHANNELS + 1] = x / self.p.width;
            out[cells * DRONE_CHANNELS + 2] = y / self.p.height;
        }
    }
}
