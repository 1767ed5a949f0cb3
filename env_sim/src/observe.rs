//! What the agents sense, step (c) of a step: the rover and comms quadrant densities (eq. 4, 5)
//! and the drone camera grid, written into [`StepOutput::obs`].
//!
//! Split from `batch.rs` so that the sensors read as one piece, apart from the dynamics that move
//! the agents and the scoring that judges the state. The squared agent-POI distances are computed
//! here once per state (`EnvBatch::fill_poi_d2`) and shared by the sensors, the dense reward
//! (`reward.rs`) and the scoring (`score.rs`).

#[cfg(doc)]
use crate::EnvState;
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

/// Where a POI lies that is `d0` from `p0` in quadrant `q0` of it and `d` from `p` in quadrant
/// `q` of it: the meeting point of the two circles that both quadrants hold, if the circles meet
/// (within a unit: densities round, and v / d reads a POI closer than 1 as at 1) and `p0` and
/// `p` are apart. Two readings of one quadrant density, each a distance once the POI's value is
/// known, locate it: how the `greedy` script and the `locate` memory find a POI.
pub fn locate_poi(
    p0: [f32; 2],
    d0: f32,
    q0: usize,
    p: [f32; 2],
    d: f32,
    q: usize,
) -> Option<[f32; 2]> {
    let base = [p[0] - p0[0], p[1] - p0[1]];
    let s = (base[0] * base[0] + base[1] * base[1]).sqrt();
    if s < 1e-3 {
        return None;
    }
    let a = (d0 * d0 - d * d + s * s) / (2.0 * s);
    let h2 = d0 * d0 - a * a;
    // Two POIs in the same cell, or one that left the radius: the circles do not meet.
    if h2 < -1.0 {
        return None;
    }
    let h = h2.max(0.0).sqrt();
    let (ux, uy) = (base[0] / s, base[1] / s);
    let mid = [p0[0] + a * ux, p0[1] + a * uy];
    [1.0f32, -1.0]
        .iter()
        .map(|&sign| [mid[0] - sign * h * uy, mid[1] + sign * h * ux])
        .find(|c| {
            quadrant(c[0] - p0[0], c[1] - p0[1]) == q0 && quadrant(c[0] - p[0], c[1] - p[1]) == q
        })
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
        let pr = self.poi_range(e);
        let scene = Scene {
            agents: PerSpecies::from_fn(|s| {
                let r = self.range(s, e);
                let a = &self.agents[s];
                Seen {
                    x: &a.x[r.clone()],
                    y: &a.y[r.clone()],
                    active: &a.active[r],
                }
            }),
            poi_x: &self.pois.x[pr.clone()],
            poi_y: &self.pois.y[pr.clone()],
            poi_ground: &self.pois.ground_value[pr],
            poi_channel: &self.poi_channel,
            position: self
                .p
                .observe_position
                .then_some((self.p.width, self.p.height)),
        };
        for s in Species::ALL {
            let dim = self.obs_dim(s);
            let r = self.range(s, e);
            for i in r.clone() {
                let row = &d2[s][(i - r.start) * n..(i - r.start + 1) * n];
                let obs = &mut out.obs[s][i * dim..(i + 1) * dim];
                let me = Sensing {
                    species: s,
                    index: i - r.start,
                    radius: self.agents[s].radius[i],
                    energy: self.energy_fraction(s, i),
                };
                match s {
                    Species::Drone => scene.drone_obs(&me, obs),
                    _ => scene.density_obs(&me, row, obs),
                }
                out.reward[s][i] = self.dense_reward(s, i, e, row);
            }
        }
    }
}

/// One episode's world as the sensors read it: where the agents are, which are active, and the
/// POIs as rovers and comms sense them. The batch lends its buffers; a recorded state
/// ([`EnvState::observe`]) builds one from its fields, so both run the same sensor code.
pub(crate) struct Scene<'a> {
    pub(crate) agents: PerSpecies<Seen<'a>>,
    pub(crate) poi_x: &'a [f32],
    pub(crate) poi_y: &'a [f32],
    /// V_k(t), or -1 for a POI rovers and comms cannot sense yet (`poi::hidden`).
    pub(crate) poi_ground: &'a [f32],
    /// [`crate::PoiKind::channel`] of each POI.
    pub(crate) poi_channel: &'a [usize],
    /// The arena's width and height when the scenario lets agents observe their own position.
    pub(crate) position: Option<(f32, f32)>,
}

/// The agents of one species in a [`Scene`], by index within the species.
pub(crate) struct Seen<'a> {
    pub(crate) x: &'a [f32],
    pub(crate) y: &'a [f32],
    pub(crate) active: &'a [bool],
}

/// The agent whose sensors are read: its species, index within it, radius (rover o, comms 5
/// or 15, drone footprint half-width h) and energy fraction.
pub(crate) struct Sensing {
    pub(crate) species: Species,
    pub(crate) index: usize,
    pub(crate) radius: f32,
    pub(crate) energy: f32,
}

impl Scene<'_> {
    /// Squared distances from agent `me` to each POI, as `EnvBatch::fill_poi_d2` computes them.
    pub(crate) fn poi_d2(&self, me: &Sensing, out: &mut Vec<f32>) {
        let a = &self.agents[me.species];
        let (x, y) = (a.x[me.index], a.y[me.index]);
        out.clear();
        out.extend(self.poi_x.iter().zip(self.poi_y).map(|(&qx, &qy)| {
            let dx = qx - x;
            let dy = qy - y;
            dx * dx + dy * dy
        }));
    }

    /// Rover and comms sensors: quadrant densities (eq. 4, 5), energy, own position.
    pub(crate) fn density_obs(&self, me: &Sensing, poi_d2: &[f32], out: &mut [f32]) {
        out.fill(0.0);
        let mine = &self.agents[me.species];
        let i = me.index;
        if !mine.active[i] {
            return;
        }
        let (x, y, r) = (mine.x[i], mine.y[i], me.radius);
        let r2 = r * r;
        let cells: &mut [f32; DENSITY_OBS_DIM - 1] =
            (&mut out[..DENSITY_OBS_DIM - 1]).try_into().unwrap();
        for (ch, other) in Species::ALL.into_iter().enumerate() {
            let a = &self.agents[other];
            let me_here = if other == me.species { i } else { usize::MAX };
            for (j, ((&ax, &ay), &on)) in a.x.iter().zip(a.y).zip(a.active).enumerate() {
                let dx = ax - x;
                let dy = ay - y;
                let d2 = dx * dx + dy * dy;
                if d2 <= r2 && on && j != me_here {
                    cells[quadrant(dx, dy) * DENSITY_CHANNELS + ch] += 1.0 / d2.sqrt().max(1.0);
                }
            }
        }
        for (k, (&d2, &v)) in poi_d2.iter().zip(self.poi_ground).enumerate() {
            if d2 <= r2 && v >= 0.0 {
                let dx = self.poi_x[k] - x;
                let dy = self.poi_y[k] - y;
                cells[quadrant(dx, dy) * DENSITY_CHANNELS + self.poi_channel[k]] +=
                    v / d2.sqrt().max(1.0);
            }
        }
        out[DENSITY_OBS_DIM - 1] = me.energy;
        if let Some((w, h)) = self.position {
            out[DENSITY_OBS_DIM] = x / w;
            out[DENSITY_OBS_DIM + 1] = y / h;
        }
    }

    /// Drone camera: per-channel counts on the 15 x 15 grid, inside the footprint only.
    pub(crate) fn drone_obs(&self, me: &Sensing, out: &mut [f32]) {
        out.fill(0.0);
        let mine = &self.agents[Species::Drone];
        let i = me.index;
        if !mine.active[i] {
            return;
        }
        let (x, y, h) = (mine.x[i], mine.y[i], me.radius);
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
            for j in 0..a.x.len() {
                if (s == Species::Drone && j == i) || !a.active[j] {
                    continue;
                }
                put(ch, a.x[j] - x, a.y[j] - y);
            }
        }
        for (&qx, &qy) in self.poi_x.iter().zip(self.poi_y) {
            put(1, qx - x, qy - y);
        }
        out[cells * DRONE_CHANNELS] = me.energy;
        if let Some((w, hh)) = self.position {
            out[cells * DRONE_CHANNELS + 1] = x / w;
            out[cells * DRONE_CHANNELS + 2] = y / hh;
        }
    }
}
