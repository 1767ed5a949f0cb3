//! The Gaussian MLP policy of one species, and its critic.

pub use crate::error::ObsLengthError;
use crate::memory::{AgentMemory, Memory};
use crate::mlp::{Features, InputMap, Mlp, Scratch};
use crate::noise::Noise;
use env_sim::{ACTION_DIM, EnvBatch, Scenario, Species, StepOutput};
use serde::{Deserialize, Serialize};

/// What a policy's shape and interface are: everything a bundle must match.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolicySpec {
    pub species: Species,
    pub obs_dim: usize,
    pub act_dim: usize,
    /// Hidden layer widths (tanh).
    pub hidden: Vec<usize>,
    /// Action ranges the squashed Gaussian maps into.
    pub low: Vec<f32>,
    pub high: Vec<f32>,
    /// How observations become network inputs (absent in checkpoints of the first version,
    /// which all used `log1p`).
    #[serde(default)]
    pub features: Features,
    /// The network reads one input beyond the observation: the agent's [`SlotIndex`] code, where it
    /// stands among the agents of its species in its team (absent in bundles and checkpoints
    /// before it, which had none).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub slot_input: bool,
    /// With `slot_input`, the slot read as its cell rather than its code: the world's width
    /// and height, and the network reads the centre of the slot's cell of a near-square grid
    /// over the world, one cell a member of its species in the team, as (x / W, y / H), two
    /// inputs ([`SlotIndex::cell`]). Absent (the code) in bundles and checkpoints before it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slot_cell: Option<[f32; 2]>,
    /// With `slot_cell`, the agents travel in packs of this many (a rover team's packs of the
    /// scenario's coupling, as the `greedy` script's rovers travel): the cell read is the
    /// pack's, one cell a pack ([`SlotIndex::pack_cell`]). Absent (packs of one, a cell each)
    /// in bundles and checkpoints before it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slot_pack: Option<u32>,
    /// With `slot_cell`, the cell read as the move toward it from the own position (the
    /// observation's last two values): its offset (dx, dy) in world units over max(2, |dx|,
    /// |dy|), the move's bound, so that within reach it is the move that lands on the cell
    /// over 2 and from afar the heading to it ([`SlotIndex::offset`]). Absent (the cell
    /// itself) in bundles and checkpoints before it.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub slot_offset: bool,
    /// What the network reads of the agent's own history after the observation and the slot
    /// code ([`Memory`]; absent in bundles and checkpoints before it, which read none).
    #[serde(default, skip_serializing_if = "Memory::is_empty")]
    pub memory: Memory,
}

/// Agent `index` of the `count` agents of one species in a team: agent ids `comms_0`, `comms_1`,
/// ... of a bundle, rows of one episode in a batch.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SlotIndex {
    pub index: usize,
    pub count: usize,
}

impl SlotIndex {
    /// The input a slot-reading network sees: (index + 1/2) / count, the slot's quantile in
    /// (0, 1). A policy maps it to a place along a curve it learns, so the k-th of n stations
    /// can go where the others do not, and n stations of any team spread along the same curve
    /// (stations that start together and see the same thing otherwise act the same).
    pub fn code(self) -> f32 {
        (self.index as f32 + 0.5) / self.count.max(1) as f32
    }

    /// The input a cell-reading network sees: the centre of this slot's cell of a near-square
    /// grid of `count` cells over a world of `world` (width, height), as (x / W, y / H), the
    /// cover point the team plan of the `greedy` script gives station `index` of `count`. A
    /// policy can go there from its own position (which it reads on the same scale) by a map
    /// about linear, where the code needs a curve it learns.
    pub fn cell(self, world: [f32; 2]) -> [f32; 2] {
        let [w, h] = world;
        let cells = env_sim::scripted::cover_cells(self.count.max(1), w, h);
        let c = cells[self.index.min(cells.len() - 1)];
        [c[0] / w, c[1] / h]
    }

    /// The cell of this slot's pack when its species travels in packs of `pack`: of `count`
    /// agents, max(1, count / pack) packs, slot k in pack k % packs (the `greedy` script's
    /// rover packs), the pack's cell of a grid of one cell a pack. Every agent of a pack reads
    /// the same cell, so one policy sends them together where the coupling needs them together;
    /// with packs of one it is [`SlotIndex::cell`].
    pub fn pack_cell(self, world: [f32; 2], pack: u32) -> [f32; 2] {
        let packs = (self.count / pack.max(1) as usize).max(1);
        SlotIndex {
            index: self.index % packs,
            count: packs,
        }
        .cell(world)
    }

    /// The input an offset-reading network sees: the cell `cell` (as [`SlotIndex::cell`] or
    /// [`SlotIndex::pack_cell`] give it) seen from the own position `pos` (x / W, y / H), as
    /// the offset (dx, dy) in world units over max(`bound`, |dx|, |dy|), `bound` the move's
    /// largest step on an axis (2 for every species). Each component lies in [-1, 1]; within
    /// reach it is the move that lands on the cell over `bound`, so going there and stopping is
    /// about an identity map, and settling there a threshold on its size.
    pub fn offset(cell: [f32; 2], pos: [f32; 2], world: [f32; 2], bound: f32) -> [f32; 2] {
        let d = [(cell[0] - pos[0]) * world[0], (cell[1] - pos[1]) * world[1]];
        let scale = d[0].abs().max(d[1].abs()).max(bound);
        [d[0] / scale, d[1] / scale]
    }

    /// The slot of agent row `row` of species `s` in `batch`: its place among its episode's
    /// agents of that species.
    pub fn of_row(batch: &EnvBatch, s: Species, row: usize) -> SlotIndex {
        let e = batch.agents(s).episode[row] as usize;
        let range = batch.range(s, e);
        SlotIndex {
            index: row - range.start,
            count: range.len(),
        }
    }
}

/// docs/LEARNER.md: two hidden layers of 64.
pub const DEFAULT_HIDDEN: [usize; 2] = [64, 64];
/// Initial log standard deviation of the pre-squash Gaussian.
pub const INITIAL_LOG_STD: f32 = -0.5;

impl PolicySpec {
    /// The spec of species `s` in `scenario`: sizes and ranges come from the scenario, never
    /// from constants.
    pub fn for_scenario(scenario: &Scenario, s: Species, hidden: &[usize]) -> PolicySpec {
        PolicySpec {
            species: s,
            obs_dim: scenario.obs_dim(s),
            act_dim: ACTION_DIM,
            hidden: hidden.to_vec(),
            low: s.action_low().to_vec(),
            high: s.action_high().to_vec(),
            features: Features::default(),
            slot_input: false,
            slot_cell: None,
            slot_pack: None,
            slot_offset: false,
            memory: Memory::default(),
        }
    }

    pub fn with_features(mut self, features: Features) -> PolicySpec {
        self.features = features;
        self
    }

    pub fn with_slot_input(mut self, slot_input: bool) -> PolicySpec {
        self.slot_input = slot_input;
        self
    }

    /// Reads the slot (when it reads it) as its cell of a grid over a `world` of width and
    /// height, or as its code (`None`).
    pub fn with_slot_cell(mut self, world: Option<[f32; 2]>) -> PolicySpec {
        self.slot_cell = world;
        self
    }

    /// Reads the slot's cell (with a `slot_cell`) as the cell of its pack of `pack` agents
    /// (`None` or 1: a cell each).
    pub fn with_slot_pack(mut self, pack: Option<u32>) -> PolicySpec {
        self.slot_pack = pack.filter(|&p| p > 1);
        self
    }

    /// Reads the slot's cell (with a `slot_cell`) as the move toward it from the own position.
    pub fn with_slot_offset(mut self, offset: bool) -> PolicySpec {
        self.slot_offset = offset;
        self
    }

    /// How many inputs the slot takes: none, its code, or its cell's x and y.
    pub fn slot_dim(&self) -> usize {
        match (self.slot_input, self.slot_cell) {
            (false, _) => 0,
            (true, None) => 1,
            (true, Some(_)) => 2,
        }
    }

    /// Appends the slot's inputs; `obs` is the observation read, whose last two values are the
    /// own position when the slot is read as an offset.
    fn push_slot(&self, slot: SlotIndex, obs: &[f32], out: &mut Vec<f32>) {
        if self.slot_input {
            match self.slot_cell {
                None => out.push(slot.code()),
                Some(world) => {
                    let cell = slot.pack_cell(world, self.slot_pack.unwrap_or(1));
                    if self.slot_offset {
                        let pos = [obs[obs.len() - 2], obs[obs.len() - 1]];
                        // Over the move's bound, as the `reach` memory feature scales.
                        out.extend(SlotIndex::offset(cell, pos, world, self.high[0]));
                    } else {
                        out.extend(cell);
                    }
                }
            }
        }
    }

    pub fn with_memory(mut self, memory: Memory) -> PolicySpec {
        self.memory = memory;
        self
    }

    /// The width of a network input row: the observation, the slot code if read, then the
    /// memory inputs.
    pub fn input_dim(&self) -> usize {
        self.obs_dim + self.slot_dim() + self.memory_dim()
    }

    /// Appends the network input row of the observation `obs` of state `step` of an agent in
    /// `slot` to `out`: the observation as it is, the slot code if this policy reads it, then
    /// what `memory` (the agent's own) holds, if it reads any.
    pub fn push_input(
        &self,
        obs: &[f32],
        slot: SlotIndex,
        step: u32,
        memory: &mut AgentMemory,
        out: &mut Vec<f32>,
    ) {
        if AgentMemory::masks(self) {
            // The observation as the rover reads it, served POIs hidden: the network and the
            // memory features that locate read the same.
            let mut seen = std::mem::take(&mut memory.seen);
            memory.see(self, step, obs, &mut seen);
            out.extend_from_slice(&seen);
            self.push_slot(slot, &seen, out);
            memory.push_inputs(self, step, &seen, out);
            memory.seen = seen;
            return;
        }
        out.extend_from_slice(obs);
        self.push_slot(slot, obs, out);
        memory.push_inputs(self, step, obs, out);
    }

    /// The input rows of agent rows `rows` of species `s` in `batch`, from `out`'s observations,
    /// with `memory[row]` the memory of each row (unused when the policy reads none).
    pub fn gather_inputs(
        &self,
        batch: &EnvBatch,
        out: &StepOutput,
        rows: impl IntoIterator<Item = usize>,
        memory: &mut [AgentMemory],
        buf: &mut Vec<f32>,
    ) {
        let s = self.species;
        let dim = batch.obs_dim(s);
        buf.clear();
        for row in rows {
            let obs = &out.obs[s][row * dim..(row + 1) * dim];
            let slot = SlotIndex::of_row(batch, s, row);
            self.push_input(obs, slot, batch.t(), &mut memory[row], buf);
        }
    }

    /// Records in each row's memory what it saw and did: `actions` holds, row after row, the
    /// actions of `rows` in order (nothing when the policy reads no memory), each landed first
    /// where the policy reads `land` ([`AgentMemory::record`]).
    pub fn record_rows(
        &self,
        batch: &EnvBatch,
        out: &StepOutput,
        rows: impl IntoIterator<Item = usize>,
        actions: &mut [f32],
        memory: &mut [AgentMemory],
    ) {
        if self.memory.is_empty() {
            return;
        }
        let dim = batch.obs_dim(self.species);
        let obs = &out.obs[self.species];
        for (j, row) in rows.into_iter().enumerate() {
            memory[row].record(
                self,
                &obs[row * dim..(row + 1) * dim],
                &mut actions[j * ACTION_DIM..(j + 1) * ACTION_DIM],
            );
        }
    }

    /// The input map of this observation layout: sensor channels, then energy and position.
    pub fn input_map(&self) -> InputMap {
        let sensors = match self.species {
            Species::Drone => env_sim::DRONE_OBS_DIM - 1,
            Species::Rover | Species::Comms => env_sim::DENSITY_OBS_DIM - 1,
        };
        InputMap {
            sensors: sensors.min(self.obs_dim),
            features: self.features,
        }
    }

    pub fn actor_sizes(&self) -> Vec<usize> {
        let mut v = vec![self.input_dim()];
        v.extend(&self.hidden);
        v.push(self.act_dim);
        v
    }

    pub fn critic_sizes(&self) -> Vec<usize> {
        let mut v = vec![self.input_dim()];
        v.extend(&self.hidden);
        v.push(1);
        v
    }
}

/// A squashed Gaussian policy: u ~ N(mlp(features(obs)), exp(log_std)), action = low + (high -
/// low) (tanh(u) + 1) / 2. The feature map is fixed ([`Features`]: all observations are >= 0 and
/// the POI densities reach 30), so a frozen policy needs no running statistics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Policy {
    pub spec: PolicySpec,
    pub actor: Mlp,
    /// State-independent log standard deviation, one per action component.
    pub log_std: Vec<f32>,
}

impl Policy {
    pub fn new(spec: PolicySpec, noise: &mut Noise) -> Policy {
        let actor = Mlp::new(&spec.actor_sizes(), 0.01, noise);
        let log_std = vec![INITIAL_LOG_STD; spec.act_dim];
        Policy {
            spec,
            actor,
            log_std,
        }
    }

    /// Maps a pre-squash sample into the action ranges.
    pub fn squash(&self, u: &[f32], action: &mut [f32]) {
        for c in 0..self.spec.act_dim {
            action[c] = crate::mlp::tanh(u[c]);
        }
        self.stretch(action);
    }

    /// Maps a sample drawn around the squashed mean (`ppo.noise = "action"`, in the squash's
    /// units) into the action ranges: clamped into [-1, 1], then stretched as a squashed value.
    pub fn clamp_onto_ranges(&self, x: &[f32], action: &mut [f32]) {
        for c in 0..self.spec.act_dim {
            action[c] = x[c].clamp(-1.0, 1.0);
        }
        self.stretch(action);
    }

    /// tanh values in [-1, 1] onto the action ranges.
    fn stretch(&self, t: &mut [f32]) {
        for c in 0..self.spec.act_dim {
            let (lo, hi) = (self.spec.low[c], self.spec.high[c]);
            t[c] = lo + (hi - lo) * 0.5 * (t[c] + 1.0);
        }
    }

    /// The Gaussian mean (pre-squash) of each input row of `obs` ([`PolicySpec::input_dim`]
    /// wide: the observation, and the slot code if read).
    pub fn mean_batch(&self, obs: &[f32], means: &mut [f32], scratch: &mut Scratch) {
        self.actor
            .forward_rows(obs, self.spec.input_map(), scratch, means);
    }

    /// Deterministic actions (the squashed mean) of each input row of `obs`, for evaluation and
    /// deployment. A row's action is bit-identical whatever else shares the batch.
    pub fn act_batch(&self, obs: &[f32], actions: &mut [f32], scratch: &mut Scratch) {
        let d = self.spec.input_dim();
        assert_eq!(obs.len() % d, 0, "input is not whole rows of {d}");
        self.act_picked(obs.chunks_exact(d), actions, scratch)
    }

    /// [`Policy::act_batch`] of input rows taken where they lie, each [`PolicySpec::input_dim`]
    /// long: a policy's agents among a batch's rows, without copying their observations.
    pub fn act_picked<'a>(
        &self,
        rows: impl ExactSizeIterator<Item = &'a [f32]>,
        actions: &mut [f32],
        scratch: &mut Scratch,
    ) {
        let a = self.spec.act_dim;
        let mut means = std::mem::take(&mut scratch.means);
        means.resize(actions.len(), 0.0);
        self.actor
            .forward_picked(rows, self.spec.input_map(), scratch, &mut means);
        // The squash's tanh over every row at once, in the vector kernel: the same bits as
        // `squash` row by row.
        crate::mlp::tanh_slice(&mut means);
        for (t, act) in means.chunks_exact_mut(a).zip(actions.chunks_exact_mut(a)) {
            self.stretch(t);
            act.copy_from_slice(t);
        }
        scratch.means = means;
    }

    /// The deterministic action of the observation `obs` of state `step` of the agent in `slot`,
    /// refusing one of the wrong length rather than acting on part of it: the entry point of an
    /// agent on a robot. `memory` is the agent's own, kept from one call to the next (a step-0
    /// observation starts it again); it records this step's observation and action.
    pub fn act(
        &self,
        obs: &[f32],
        slot: SlotIndex,
        step: u32,
        memory: &mut AgentMemory,
        scratch: &mut Scratch,
    ) -> Result<Vec<f32>, ObsLengthError> {
        if obs.len() != self.spec.obs_dim {
            return Err(ObsLengthError {
                species: self.spec.species,
                expected: self.spec.obs_dim,
                got: obs.len(),
            });
        }
        let mut input = std::mem::take(&mut scratch.input);
        input.clear();
        self.spec.push_input(obs, slot, step, memory, &mut input);
        let mut action = vec![0.0; self.spec.act_dim];
        self.act_batch(&input, &mut action, scratch);
        scratch.input = input;
        memory.record(&self.spec, obs, &mut action);
        Ok(action)
    }

    /// Deterministic actions of every agent row of this policy's species in `batch`, from
    /// `out`'s observations, written into `actions` (rows of [`ACTION_DIM`]): straight from the
    /// observations, or through gathered input rows when the policy reads its slot or memory.
    /// `memory` holds one memory per row (grown to the rows if short); the active rows record
    /// their step in it.
    pub fn act_all(
        &self,
        batch: &EnvBatch,
        out: &StepOutput,
        memory: &mut Vec<AgentMemory>,
        actions: &mut [f32],
        scratch: &mut Scratch,
    ) {
        let s = self.spec.species;
        if !self.spec.reads_beyond_observation() {
            self.act_batch(&out.obs[s], actions, scratch);
            return;
        }
        let rows = batch.agent_count(s);
        memory.resize_with(rows, AgentMemory::default);
        let mut input = std::mem::take(&mut scratch.input);
        self.spec
            .gather_inputs(batch, out, 0..rows, memory, &mut input);
        self.act_batch(&input, actions, scratch);
        scratch.input = input;
        let active = &batch.agents(s).active;
        for r in (0..rows).filter(|&r| active[r]) {
            let dim = batch.obs_dim(s);
            memory[r].record(
                &self.spec,
                &out.obs[s][r * dim..(r + 1) * dim],
                &mut actions[r * ACTION_DIM..(r + 1) * ACTION_DIM],
            );
        }
    }

    /// Lowers every log std above `max` to it (`PpoConfig::max_log_std`); `None` changes
    /// nothing.
    pub fn cap_log_std(&mut self, max: Option<f32>) {
        if let Some(m) = max {
            self.log_std.iter_mut().for_each(|l| *l = l.min(m));
        }
    }

    /// log N(u; mean, exp(log_std)) summed over the action components.
    pub fn log_prob(&self, mean: &[f32], u: &[f32]) -> f32 {
        let mut lp = 0.0;
        for c in 0..self.spec.act_dim {
            let z = (u[c] - mean[c]) * (-self.log_std[c]).exp();
            lp += -0.5 * z * z - self.log_std[c] - 0.5 * (std::f32::consts::TAU).ln();
        }
        lp
    }
}

/// The value function of PPO: same body, one output.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Critic {
    pub net: Mlp,
    /// Running standard deviation of the discounted return, which rewards are divided by when
    /// PPO scales rewards (0: not measured yet). It lives with the critic because the critic's
    /// targets are in its units, and both carry over from one island candidate to the next.
    #[serde(default)]
    pub reward_scale: f32,
    /// The curiosity module of an ICM learner (`ppo.curiosity` above 0), trained with the
    /// critic and carried with it.
    #[cfg(feature = "train")]
    #[serde(default)]
    pub curiosity: Option<crate::curiosity::Curiosity>,
    /// The critic also reads the fraction of the episode gone, t / T, after the policy's
    /// inputs (`ppo.critic_time`). The actor never does: it acts on the observation alone.
    #[serde(default)]
    pub time_input: bool,
}

impl Critic {
    /// A fresh critic for `spec`'s policy, reading the episode's time too when `time_input`.
    pub fn new(spec: &PolicySpec, time_input: bool, noise: &mut Noise) -> Critic {
        let mut sizes = spec.critic_sizes();
        sizes[0] += usize::from(time_input);
        Critic {
            net: Mlp::new(&sizes, 1.0, noise),
            reward_scale: 0.0,
            #[cfg(feature = "train")]
            curiosity: None,
            time_input,
        }
    }

    /// Folds one rollout's discounted returns (rewards step-major, `rows` per step, `valid`
    /// marking live samples) into the running scale and returns it (at least 1e-3).
    pub fn update_reward_scale(
        &mut self,
        reward: &[f32],
        valid: &[bool],
        rows: usize,
        gamma: f32,
    ) -> f32 {
        let steps = reward.len() / rows.max(1);
        let (mut n, mut sum, mut sq) = (0.0f64, 0.0f64, 0.0f64);
        for r in 0..rows {
            let mut g = 0.0f64;
            for t in (0..steps).rev() {
                let k = t * rows + r;
                if !valid[k] {
                    g = 0.0;
                    continue;
                }
                g = reward[k] as f64 + gamma as f64 * g;
                n += 1.0;
                sum += g;
                sq += g * g;
            }
        }
        if n > 0.0 {
            let var = (sq / n - (sum / n).powi(2)).max(0.0);
            let sd = var.sqrt() as f32;
            self.reward_scale = if self.reward_scale > 0.0 {
                0.9 * self.reward_scale + 0.1 * sd
            } else {
                sd
            };
        }
        self.reward_scale.max(1e-3)
    }

    /// Values of each row of `obs` (with t / T appended to each row when the critic reads the
    /// time), with the policy's input map.
    pub fn values(&self, obs: &[f32], map: InputMap, scratch: &mut Scratch, out: &mut [f32]) {
        self.net.forward_rows(obs, map, scratch, out);
    }
}
