//! The batched simulator: many episodes stepped together, struct-of-arrays, no allocation per step.
//!
//! Agents of one species are stored episode-major (all rovers of episode 0, then of episode 1, ...)
//! and so are the observation, action and reward buffers, so a policy reads a whole species across
//! all episodes as one contiguous matrix. Episodes may have different team compositions (the
//! mainland evaluates sampled teams together); all share the scenario and step in lockstep.
//!
//! This file holds the batch's state and the dynamics of a step: (a) actions, clamped and paid
//! for, (b) detection, POI values; then [`EnvBatch::step`] hands the new state to the sensors
//! (`observe.rs`, (c)), the reward (`reward.rs`) and the scoring (`score.rs`, (d)). Those files
//! add `impl EnvBatch` blocks that read the batch's `pub(crate)` fields directly, in the hot loop,
//! without accessors.

use crate::error::{Error, Result};
use crate::reward::RewardKind;
use crate::rng::EpisodeRng;
use crate::scenario::{Scenario, TeamSpec};
use crate::species::*;
use std::ops::Range;

use crate::poi::PoiSpec;

/// Marks "no agent" in credit and detector slots.
pub const NO_AGENT: u32 = u32::MAX;

/// Per-species arrays of one kind of agent, episode-major.
#[derive(Clone, Debug, Default)]
pub struct Agents {
    pub x: Vec<f32>,
    pub y: Vec<f32>,
    /// Drone height dz; 0 on the ground.
    pub z: Vec<f32>,
    /// Current observation radius: rover o, comms 5 or 15, drone footprint half-width 5 dz.
    pub radius: Vec<f32>,
    /// Energy left in units (rovers, drones with limited energy); unused otherwise.
    pub energy: Vec<f32>,
    pub active: Vec<bool>,
    /// Comms only: settled for good.
    pub settled: Vec<bool>,
    /// Index of the episode each agent belongs to.
    pub episode: Vec<u32>,
}

/// POI state of every episode; POI k of episode e is at index `e * n_pois + k`.
#[derive(Clone, Debug, Default)]
pub struct Pois {
    pub spec: Vec<PoiSpec>,
    pub x: Vec<f32>,
    pub y: Vec<f32>,
    /// Current value V_k(t).
    pub value: Vec<f32>,
    /// The value as rovers and comms sense it: V_k(t), or -1 for an undetected low-power POI.
    pub ground_value: Vec<f32>,
    pub detected: Vec<bool>,
    /// The drone (index within its episode) that first detected it; `NO_AGENT` if none did.
    pub detected_by_drone: Vec<u32>,
    /// Best score over the states so far.
    pub best: Vec<f32>,
    /// First state on which `best` was reached.
    pub best_step: Vec<u32>,
    /// The rovers (episode indices) credited on `best_step`, `max_coupling` slots per POI.
    pub credit_rovers: Vec<u32>,
    /// The comms station credited on `best_step`.
    pub credit_comms: Vec<u32>,
}

/// What a step writes: observations and dense rewards, species by species, episode-major.
#[derive(Clone, Debug, Default)]
pub struct StepOutput {
    /// `obs[s]` holds `agents(s) x obs_dim(s)` values.
    pub obs: PerSpecies<Vec<f32>>,
    /// `reward[s]` holds the reward of each agent on the new state: eq. 10's dense reward, or
    /// the credited increments (see [`RewardKind`]).
    pub reward: PerSpecies<Vec<f32>>,
}

/// Hot copies of the scenario's numbers.
#[derive(Clone, Debug)]
pub(crate) struct Params {
    pub(crate) width: f32,
    pub(crate) height: f32,
    pub(crate) start_square: f32,
    pub(crate) steps: u32,
    pub(crate) observe_position: bool,
    pub(crate) require_comms: bool,
    pub(crate) start_energy: PerSpecies<Option<f32>>,
    pub(crate) rover_initial_radius: f32,
    pub(crate) rover_fixed_radius: Option<f32>,
}

/// Many episodes of one scenario, stepped in lockstep. The fields other files of the crate work
/// on (`observe.rs`, `score.rs`, `reward.rs`) are `pub(crate)`.
#[derive(Clone, Debug)]
pub struct EnvBatch {
    scenario: Scenario,
    pub(crate) p: Params,
    pub(crate) teams: Vec<TeamSpec>,
    /// `offsets[s][e]..offsets[s][e + 1]` are the agents of species s in episode e.
    offsets: PerSpecies<Vec<usize>>,
    pub(crate) agents: PerSpecies<Agents>,
    pub(crate) pois: Pois,
    pub(crate) n_pois: usize,
    /// Sensor channel of each POI ([`crate::PoiKind::channel`]).
    pub(crate) poi_channel: Vec<usize>,
    pub(crate) max_coupling: usize,
    any_low_power: bool,
    seeds: Vec<u64>,
    rngs: Vec<EpisodeRng>,
    pub(crate) t: u32,
    started: bool,
    /// (distance, rover index) of the rovers covering one POI; reused, never reallocated.
    pub(crate) scratch: Vec<(f32, u32)>,
    /// Squared distances from each agent of one episode to each POI, row per agent: computed once
    /// per state and shared by the sensors, the dense reward and the scoring.
    poi_d2: PerSpecies<Vec<f32>>,
    reward_kind: RewardKind,
    /// The increment reward's memory of the previous state: POIs' running best and first
    /// detecting drone, for the whole batch.
    prev_best: Vec<f32>,
    prev_drone: Vec<u32>,
}

impl EnvBatch {
    /// One episode per team. Call [`EnvBatch::reset`] before stepping.
    pub fn new(scenario: &Scenario, teams: Vec<TeamSpec>) -> Result<EnvBatch> {
        if scenario.is_staged() {
            return Err(Error::Staged {
                scenario: scenario.name.clone(),
            });
        }
        if teams.is_empty() {
            return Err(Error::NoEpisodes);
        }
        let p = Params {
            width: scenario.world.width,
            height: scenario.world.height,
            start_square: scenario.world.start_square,
            steps: scenario.steps,
            observe_position: scenario.observe_position,
            require_comms: scenario.require_comms,
            start_energy: PerSpecies::from_fn(|s| scenario.start_energy(s)),
            rover_initial_radius: scenario
                .rover
                .fixed_radius
                .unwrap_or(scenario.rover.initial_radius),
            rover_fixed_radius: scenario.rover.fixed_radius,
        };
        let mut spec = Vec::new();
        for g in &scenario.pois {
            for j in 0..g.count {
                spec.push(PoiSpec::of_group(g, j));
            }
        }
        let n_pois = spec.len();
        let max_coupling = spec.iter().map(|s| s.coupling as usize).max().unwrap_or(1);
        let n = teams.len();
        let offsets = PerSpecies::from_fn(|s| {
            let mut o = Vec::with_capacity(n + 1);
            o.push(0);
            for t in &teams {
                o.push(o.last().unwrap() + t.count(s));
            }
            o
        });
        let agents = PerSpecies::from_fn(|s| {
            let m = offsets[s][n];
            let mut a = Agents {
                x: vec![0.0; m],
                y: vec![0.0; m],
                z: vec![0.0; m],
                radius: vec![0.0; m],
                energy: vec![0.0; m],
                active: vec![true; m],
                settled: vec![false; m],
                episode: vec![0; m],
            };
            for e in 0..n {
                for i in offsets[s][e]..offsets[s][e + 1] {
                    a.episode[i] = e as u32;
                }
            }
            a
        });
        let total = n * n_pois;
        let pois = Pois {
            spec,
            x: vec![0.0; total],
            y: vec![0.0; total],
            value: vec![0.0; total],
            ground_value: vec![0.0; total],
            detected: vec![false; total],
            detected_by_drone: vec![NO_AGENT; total],
            best: vec![0.0; total],
            best_step: vec![0; total],
            credit_rovers: vec![NO_AGENT; total * max_coupling],
            credit_comms: vec![NO_AGENT; total],
        };
        let max_rovers = teams.iter().map(|t| t.rovers).max().unwrap_or(0);
        let poi_d2 = PerSpecies::from_fn(|s| {
            vec![0.0; teams.iter().map(|t| t.count(s)).max().unwrap_or(0) * n_pois]
        });
        let poi_channel = pois.spec.iter().map(|s| s.kind().channel()).collect();
        Ok(EnvBatch {
            any_low_power: pois.spec.iter().any(|s| s.low_power),
            poi_channel,
            scenario: scenario.clone(),
            p,
            teams,
            offsets,
            agents,
            pois,
            n_pois,
            max_coupling,
            seeds: vec![0; n],
            rngs: vec![EpisodeRng::new(0); n],
            t: 0,
            started: false,
            scratch: Vec::with_capacity(max_rovers),
            poi_d2,
            reward_kind: RewardKind::Dense,
            prev_best: vec![0.0; total],
            prev_drone: vec![NO_AGENT; total],
        })
    }

    /// Which reward the steps write (default: eq. 10's dense reward).
    pub fn set_reward(&mut self, kind: RewardKind) {
        self.reward_kind = kind;
    }

    pub fn reward_kind(&self) -> RewardKind {
        self.reward_kind
    }

    /// `n` episodes of the same team.
    pub fn uniform(scenario: &Scenario, team: TeamSpec, n: usize) -> Result<EnvBatch> {
        EnvBatch::new(scenario, vec![team; n])
    }

    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }
    pub fn episodes(&self) -> usize {
        self.teams.len()
    }
    pub fn team(&self, e: usize) -> TeamSpec {
        self.teams[e]
    }
    pub fn teams(&self) -> &[TeamSpec] {
        &self.teams
    }
    pub fn seed(&self, e: usize) -> u64 {
        self.seeds[e]
    }
    /// Index of the current state: 0 after reset, `steps` when done.
    pub fn t(&self) -> u32 {
        self.t
    }
    pub fn is_done(&self) -> bool {
        self.started && self.t >= self.p.steps
    }
    pub fn n_pois(&self) -> usize {
        self.n_pois
    }
    pub fn obs_dim(&self, s: Species) -> usize {
        s.obs_dim(self.p.observe_position)
    }
    /// Number of agents of species `s` over all episodes.
    pub fn agent_count(&self, s: Species) -> usize {
        *self.offsets[s].last().unwrap()
    }
    /// Rows of species `s` that belong to episode `e`.
    pub fn range(&self, s: Species, e: usize) -> Range<usize> {
        self.offsets[s][e]..self.offsets[s][e + 1]
    }
    pub fn poi_range(&self, e: usize) -> Range<usize> {
        e * self.n_pois..(e + 1) * self.n_pois
    }
    pub fn agents(&self, s: Species) -> &Agents {
        &self.agents[s]
    }
    pub fn pois(&self) -> &Pois {
        &self.pois
    }
    pub fn max_coupling(&self) -> usize {
        self.max_coupling
    }

    /// Energy left as a fraction of the start energy; 1 when unlimited.
    pub fn energy_fraction(&self, s: Species, i: usize) -> f32 {
        match self.p.start_energy[s] {
            Some(e0) => self.agents[s].energy[i] / e0,
            None => 1.0,
        }
    }

    /// Buffers of the right sizes for this batch's observations and rewards.
    pub fn new_output(&self) -> StepOutput {
        StepOutput {
            obs: PerSpecies::from_fn(|s| vec![0.0; self.agent_count(s) * self.obs_dim(s)]),
            reward: PerSpecies::from_fn(|s| vec![0.0; self.agent_count(s)]),
        }
    }

    /// An action buffer of the right sizes, all zeros.
    pub fn new_actions(&self) -> PerSpecies<Vec<f32>> {
        PerSpecies::from_fn(|s| vec![0.0; self.agent_count(s) * ACTION_DIM])
    }

    /// Places every episode anew from its seed and produces state 0.
    pub fn reset(&mut self, seeds: &[u64], out: &mut StepOutput) -> Result<()> {
        self.restart(seeds, None, out)
    }

    /// As [`EnvBatch::reset`], but the agents start where `positions` says (world units, per
    /// species in the batch's agent order, clamped into the world; a non-finite one keeps the
    /// seed's place): a fleet's robots stand where they stand. The POIs, energies and radii are
    /// the seed's. Given the seed's own start positions, it is `reset`, bit for bit.
    ///
    /// # Panics
    /// If a species' `positions` has not one entry per agent.
    pub fn reset_to(
        &mut self,
        seeds: &[u64],
        positions: &PerSpecies<Vec<[f32; 2]>>,
        out: &mut StepOutput,
    ) -> Result<()> {
        self.restart(seeds, Some(positions), out)
    }

    fn restart(
        &mut self,
        seeds: &[u64],
        positions: Option<&PerSpecies<Vec<[f32; 2]>>>,
        out: &mut StepOutput,
    ) -> Result<()> {
        if seeds.len() != self.episodes() {
            return Err(Error::SeedCount {
                seeds: seeds.len(),
                episodes: self.episodes(),
            });
        }
        self.t = 0;
        self.started = true;
        self.prev_best.fill(0.0);
        self.prev_drone.fill(NO_AGENT);
        for (e, &seed) in seeds.iter().enumerate().take(self.episodes()) {
            self.seeds[e] = seed;
            self.rngs[e] = EpisodeRng::new(seed);
            self.place(e);
        }
        if let Some(positions) = positions {
            self.move_to(positions);
        }
        self.update_values();
        for e in 0..self.episodes() {
            self.detect(e);
        }
        self.update_ground_values();
        self.observe_and_score(out);
        Ok(())
    }

    /// Applies `actions` (per species, episode-major, [`ACTION_DIM`] per agent) and produces the
    /// next state.
    ///
    /// # Panics
    /// If the batch was not reset, is done, or a buffer has the wrong length: these are bugs in the
    /// caller, not conditions of the world.
    pub fn step(&mut self, actions: &PerSpecies<Vec<f32>>, out: &mut StepOutput) {
        self.advance(actions, None, out);
    }

    /// As [`EnvBatch::step`], but every agent still active after the actions ends where
    /// `positions` says (world units, per species in the batch's agent order, clamped into the
    /// world; a non-finite one is ignored), not where its move would have put it: what a fleet measured its robots at after
    /// they tracked the moves. The actions still set the radii, the drones' heights, the
    /// stations' settling and the energy paid (a move costs what the action asked). Given the
    /// positions `step` would reach, it is `step`, bit for bit.
    ///
    /// # Panics
    /// As `step`, and if a species' `positions` has not one entry per agent.
    pub fn step_to(
        &mut self,
        actions: &PerSpecies<Vec<f32>>,
        positions: &PerSpecies<Vec<[f32; 2]>>,
        out: &mut StepOutput,
    ) {
        self.advance(actions, Some(positions), out);
    }

    /// One step: the actions, then (`step_to`) the measured positions, then the new state.
    fn advance(
        &mut self,
        actions: &PerSpecies<Vec<f32>>,
        positions: Option<&PerSpecies<Vec<[f32; 2]>>>,
        out: &mut StepOutput,
    ) {
        assert!(self.started, "EnvBatch::step before reset");
        assert!(!self.is_done(), "EnvBatch::step after the last step");
        for s in Species::ALL {
            assert_eq!(
                actions[s].len(),
                self.agent_count(s) * ACTION_DIM,
                "{s} action buffer length"
            );
            if let Some(p) = positions {
                assert_eq!(p[s].len(), self.agent_count(s), "{s} positions");
            }
        }
        self.t += 1;
        self.apply_actions(actions);
        if let Some(positions) = positions {
            self.move_to(positions);
        }
        self.update_values();
        for e in 0..self.episodes() {
            self.detect(e);
        }
        self.update_ground_values();
        self.observe_and_score(out);
    }

    /// Every active agent to its given position, clamped into the world.
    fn move_to(&mut self, positions: &PerSpecies<Vec<[f32; 2]>>) {
        let (w, h) = (self.p.width, self.p.height);
        for s in Species::ALL {
            assert_eq!(positions[s].len(), self.agent_count(s), "{s} positions");
            let a = &mut self.agents[s];
            for (i, &[x, y]) in positions[s].iter().enumerate() {
                // A position that is not a number leaves the agent where it is.
                if a.active[i] && x.is_finite() && y.is_finite() {
                    a.x[i] = x.clamp(0.0, w);
                    a.y[i] = y.clamp(0.0, h);
                }
            }
        }
    }

    fn place(&mut self, e: usize) {
        let p = &self.p;
        let start = &self.scenario.start;
        let rng = &mut self.rngs[e];
        let (cx, cy, half) = (p.width / 2.0, p.height / 2.0, p.start_square / 2.0);
        for s in Species::ALL {
            let a = &mut self.agents[s];
            let fixed = start.of(s);
            for i in self.offsets[s][e]..self.offsets[s][e + 1] {
                if let Some(&[x, y]) = fixed.get(i - self.offsets[s][e]) {
                    (a.x[i], a.y[i]) = (x, y);
                } else {
                    a.x[i] = rng.uniform(cx - half, cx + half);
                    a.y[i] = rng.uniform(cy - half, cy + half);
                }
                a.active[i] = true;
                a.settled[i] = false;
                a.energy[i] = p.start_energy[s].unwrap_or(0.0);
                let (z, r) = match s {
                    Species::Rover => (0.0, p.rover_initial_radius),
                    Species::Drone => (1.0, DRONE_FOOTPRINT_PER_HEIGHT),
                    Species::Comms => (0.0, COMMS_MOVING_RADIUS),
                };
                a.z[i] = z;
                a.radius[i] = r;
            }
        }
        let mc = self.max_coupling;
        for k in 0..self.n_pois {
            let g = e * self.n_pois + k;
            let [x, y] = match self.pois.spec[k].fixed {
                Some(xy) => xy,
                None => loop {
                    let x = rng.uniform(0.0, p.width);
                    let y = rng.uniform(0.0, p.height);
                    if (x - cx).abs() > half || (y - cy).abs() > half {
                        break [x, y];
                    }
                },
            };
            self.pois.x[g] = x;
            self.pois.y[g] = y;
            self.pois.detected[g] = false;
            self.pois.detected_by_drone[g] = NO_AGENT;
            self.pois.best[g] = 0.0;
            self.pois.best_step[g] = 0;
            self.pois.credit_comms[g] = NO_AGENT;
            self.pois.credit_rovers[g * mc..(g + 1) * mc].fill(NO_AGENT);
        }
    }

    fn apply_actions(&mut self, actions: &PerSpecies<Vec<f32>>) {
        let (w, h) = (self.p.width, self.p.height);
        for s in Species::ALL {
            let e0 = self.p.start_energy[s];
            let fixed_radius = self.p.rover_fixed_radius;
            let a = &mut self.agents[s];
            let act = &actions[s];
            for i in 0..a.x.len() {
                if !a.active[i] {
                    continue;
                }
                let [dx, dy, u] = s.clamp_action([act[i * 3], act[i * 3 + 1], act[i * 3 + 2]]);
                let v = (dx * dx + dy * dy).sqrt();
                match s {
                    Species::Comms => {
                        if a.settled[i] {
                            continue;
                        }
                        if u >= 0.5 {
                            a.settled[i] = true;
                            a.radius[i] = COMMS_SETTLED_RADIUS;
                            continue;
                        }
                        a.radius[i] = COMMS_MOVING_RADIUS;
                    }
                    Species::Rover | Species::Drone => {
                        let (radius, cost) = if s == Species::Rover {
                            let o = fixed_radius.unwrap_or(u);
                            (o, s.energy_cost(o, v))
                        } else {
                            (DRONE_FOOTPRINT_PER_HEIGHT * u, s.energy_cost(u, v))
                        };
                        if e0.is_some() {
                            if a.energy[i] < cost {
                                a.active[i] = false;
                                continue;
                            }
                            a.energy[i] -= cost;
                        }
                        a.radius[i] = radius;
                        if s == Species::Drone {
                            a.z[i] = u;
                        }
                    }
                }
                a.x[i] = (a.x[i] + dx).clamp(0.0, w);
                a.y[i] = (a.y[i] + dy).clamp(0.0, h);
            }
        }
    }

    fn update_values(&mut self) {
        let t = self.t as f32;
        let n = self.n_pois;
        let spec = &self.pois.spec;
        for values in self.pois.value.chunks_exact_mut(n) {
            for (v, spec) in values.iter_mut().zip(spec) {
                *v = spec.value_at(t);
            }
        }
    }

    fn update_ground_values(&mut self) {
        let p = &mut self.pois;
        let n = self.n_pois;
        for ((ground, value), detected) in p
            .ground_value
            .chunks_exact_mut(n)
            .zip(p.value.chunks_exact(n))
            .zip(p.detected.chunks_exact(n))
        {
            for k in 0..n {
                ground[k] = if p.spec[k].hidden(detected[k]) {
                    -1.0
                } else {
                    value[k]
                };
            }
        }
    }

    /// Drones detect the low-power POIs under their footprints, then each rover in agent order
    /// draws its chance (o / 100) for each undetected one within its radius.
    fn detect(&mut self, e: usize) {
        if !self.any_low_power {
            return;
        }
        let pois = &mut self.pois;
        let drones = &self.agents[Species::Drone];
        let rovers = &self.agents[Species::Rover];
        let d0 = self.offsets[Species::Drone][e];
        let r0 = self.offsets[Species::Rover][e];
        for k in e * self.n_pois..(e + 1) * self.n_pois {
            if !pois.spec[k - e * self.n_pois].hidden(pois.detected[k]) {
                continue;
            }
            let mut best = (f32::INFINITY, NO_AGENT);
            for j in self.offsets[Species::Drone][e]..self.offsets[Species::Drone][e + 1] {
                if !drones.active[j] {
                    continue;
                }
                let dx = pois.x[k] - drones.x[j];
                let dy = pois.y[k] - drones.y[j];
                let h = drones.radius[j];
                if dx.abs() <= h && dy.abs() <= h {
                    let d2 = dx * dx + dy * dy;
                    if d2 < best.0 {
                        best = (d2, (j - d0) as u32);
                    }
                }
            }
            if best.1 != NO_AGENT {
                pois.detected[k] = true;
                pois.detected_by_drone[k] = best.1;
            }
        }
        let rng = &mut self.rngs[e];
        for i in r0..self.offsets[Species::Rover][e + 1] {
            if !rovers.active[i] {
                continue;
            }
            let o = rovers.radius[i];
            for k in e * self.n_pois..(e + 1) * self.n_pois {
                if !pois.spec[k - e * self.n_pois].hidden(pois.detected[k]) {
                    continue;
                }
                let dx = pois.x[k] - rovers.x[i];
                let dy = pois.y[k] - rovers.y[i];
                if dx * dx + dy * dy <= o * o && rng.next_f32() < o / 100.0 {
                    pois.detected[k] = true;
                }
            }
        }
    }

    /// Steps (c) and (d) of a state, episode by episode: the distances, the sensors and the
    /// dense reward (`observe.rs`, `reward.rs`), the scoring (`score.rs`), then the increment
    /// reward when the batch writes it.
    /// The observations of the current state written again into `out` (scores and rewards
    /// untouched): after [`EnvBatch::set_energy_fraction`], whose energy the sensors read.
    pub fn reobserve(&mut self, out: &mut StepOutput) {
        let mut d2 = std::mem::take(&mut self.poi_d2);
        for e in 0..self.episodes() {
            self.fill_poi_d2(e, &mut d2);
            self.observe_episode(e, &d2, out);
        }
        self.poi_d2 = d2;
    }

    fn observe_and_score(&mut self, out: &mut StepOutput) {
        for s in Species::ALL {
            let dim = self.obs_dim(s);
            assert_eq!(
                out.obs[s].len(),
                self.agent_count(s) * dim,
                "{s} observation buffer length"
            );
            assert_eq!(
                out.reward[s].len(),
                self.agent_count(s),
                "{s} reward buffer length"
            );
        }
        let mut d2 = std::mem::take(&mut self.poi_d2);
        let increment = self.reward_kind.is_increment();
        for e in 0..self.episodes() {
            self.fill_poi_d2(e, &mut d2);
            self.observe_episode(e, &d2, out);
            self.score_episode(e, &d2);
            if increment {
                let pr = self.poi_range(e);
                self.increment_reward(
                    e,
                    &self.prev_best[pr.clone()],
                    &self.prev_drone[pr.clone()],
                    &d2,
                    out,
                );
                let (best, drone) = (
                    &self.pois.best[pr.clone()],
                    &self.pois.detected_by_drone[pr.clone()],
                );
                self.prev_best[pr.clone()].copy_from_slice(best);
                self.prev_drone[pr].copy_from_slice(drone);
            }
        }
        self.poi_d2 = d2;
    }

    /// Sets POI `k`'s (its index within an episode) value on every state to what its kind's rule
    /// gives from `base_value` (its group's value until now; batch-wide, as a group's value
    /// is), and its position in episode `e` to `position` (world units, clamped into the world):
    /// a POI that a fleet's detector reports while the episode runs, in a slot held back until
    /// then. `base_value` 0 holds a slot back: worth nothing, no agent senses or captures it.
    /// The position is also where the next reset puts POI `k` of every episode, so a POI placed
    /// before [`EnvBatch::reset`] is there from the first state on; mid-episode, the
    /// observations already written are those of the world before it, and the next step senses
    /// and scores it.
    pub fn place_poi(&mut self, e: usize, k: usize, position: [f32; 2], base_value: f32) {
        assert!(k < self.n_pois, "POI {k} of {}", self.n_pois);
        let [x, y] = [
            position[0].clamp(0.0, self.p.width),
            position[1].clamp(0.0, self.p.height),
        ];
        self.pois.spec[k].base_value = base_value.max(0.0);
        self.pois.spec[k].fixed = Some([x, y]);
        let g = e * self.n_pois + k;
        self.pois.x[g] = x;
        self.pois.y[g] = y;
        self.update_values();
        self.update_ground_values();
    }

    /// Marks agent `i` (batch-wide index) of species `s` inactive for the rest of its episode,
    /// as if its energy had run out: a robot lost to the simulator (a node that stopped
    /// answering) counts for nothing from the next step on.
    pub fn deactivate(&mut self, s: Species, i: usize) {
        self.agents[s].active[i] = false;
    }

    /// Marks agent `i` of species `s` active again: a fleet's robot whose pose came back after
    /// [`EnvBatch::deactivate`] for a lost pose. The caller reactivates only what it deactivated
    /// itself: an agent out of energy stays out.
    pub fn reactivate(&mut self, s: Species, i: usize) {
        self.agents[s].active[i] = true;
    }

    /// Sets agent `i`'s energy left to `fraction` of its start energy (a robot's battery
    /// reading); no effect for a species whose energy is unlimited. The observations already
    /// written read the old energy: [`EnvBatch::reobserve`] writes them again.
    pub fn set_energy_fraction(&mut self, s: Species, i: usize, fraction: f32) {
        if let Some(e0) = self.p.start_energy[s] {
            let f = if fraction.is_finite() {
                fraction.clamp(0.0, 1.0)
            } else {
                1.0
            };
            self.agents[s].energy[i] = e0 * f;
        }
    }
}
