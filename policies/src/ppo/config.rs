//! PPO's hyperparameters: [`PpoConfig`] (a training config's `[ppo]` table, docs/LEARNER.md's
//! defaults), its validation, and [`Backend`], the choice of what computes the gradients. Apart
//! from the trainer because the learner's config reads, writes and validates it on its own.

use env_sim::{RewardKind, Species};
use serde::{Deserialize, Serialize};

/// PPO hyperparameters; defaults are docs/LEARNER.md's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PpoConfig {
    pub gamma: f32,
    pub gae_lambda: f32,
    pub clip: f32,
    pub lr: f64,
    pub epochs: usize,
    pub minibatch: usize,
    pub max_grad_norm: f32,
    pub value_coef: f32,
    /// How observations become network inputs (new policies; a retrained one keeps its own).
    pub features: crate::mlp::Features,
    /// The species whose new policies also read their [`SlotIndex`](crate::SlotIndex) code
    /// (agent k of the n of its species in the team, as (k + 1/2) / n): one policy can then send
    /// each of n stations that start together to a place of its own. The default is `[comms]`
    /// (read as a cell, [`SlotEncoding::Cell`]); empty is the paper's networks, which see the
    /// observation alone. Not in the paper.
    pub slot_input: Vec<Species>,
    /// How a slot-reading network reads its slot: `code`, (k + 1/2) / n, one input; or `cell`,
    /// the centre of slot k's cell of a near-square grid of n cells over the world, as
    /// (x / W, y / H), two inputs on the own position's scale (the cover point the `greedy`
    /// script's team plan gives station k of n), so that going there from the own position is
    /// about a linear map; or `offset`, that cell read as the move toward it from the own
    /// position ([`SlotIndex::offset`](crate::SlotIndex::offset)), so that going there and
    /// stopping is about an identity map. `offset` is the default. Not in the paper.
    pub slot_encoding: SlotEncoding,
    /// What new policies remember of their own history and read after the observation (and
    /// the slot code): any of [`MemoryFeature`](crate::MemoryFeature)'s. Each agent computes
    /// them from its own observations and actions alone, reset each episode, in every path that
    /// runs the policy. The default is `[served]`; empty is the paper's networks, which see the
    /// observation alone. Not in the paper.
    pub memory: Vec<crate::MemoryFeature>,
    /// Rewards divided by a running estimate of the standard deviation of the discounted
    /// return before GAE, so that the value loss and the learning rate mean the same on every
    /// species and scenario (dense rewards reach 30 per step on timed POIs). Not in the paper.
    pub scale_rewards: bool,
    /// The reward trained on: `dense` (eq. 10, the paper's) or `increment` (the team-fitness
    /// gains credited to the agents that earned them; see `env_sim::RewardKind`). Under
    /// `increment` the island world captures without comms (rovers are alone there).
    pub reward: RewardKind,
    /// Environment copies rolled out together per update (one episode each).
    pub envs: usize,
    /// eta of the intrinsic curiosity module (the ICM baseline): each transition's reward gains
    /// eta * 0.5 * ||f(phi(s), a) - phi(s')||^2 (see `curiosity`). 0, the default, is no module.
    pub curiosity: f32,
    /// The critic also reads the fraction of the episode gone, t / T (the actor does not: it
    /// acts on the observation alone, as the rules give it). Episodes end at a fixed T, so the
    /// return still to come depends on the time left, which no observation holds; a critic
    /// without it averages over every time an observation can occur, and a rover that burns
    /// its energy early is judged against rovers that reach the same energy late (Pardo et
    /// al. 2018, "Time limits in reinforcement learning"). Training-only: bundles and the
    /// agent nodes are unchanged. `false` is the paper's critic.
    pub critic_time: bool,
    /// What computes the update's gradients: `fused`, the hand-written passes of
    /// `backprop` (the default, several times faster at these sizes), or `candle`'s
    /// autograd of the same loss (the reference they are tested against). Both feed the same
    /// gradient clip and Adam step.
    pub backend: Backend,
    pub hidden: Vec<usize>,
    /// The largest log standard deviation of the exploration noise (pre-squash), enforced on
    /// the policy PPO starts from and after every Adam step; none (the default) leaves it free.
    /// Teams are scored on the deterministic action (the mean), so what PPO improves is the
    /// noisy policy of its rollouts: with the noise free to grow (learned log-stds reach +0.5,
    /// a pre-squash std of 1.6 and a rover's move nearly uniform on [-2, 2]), the rollouts
    /// credit behaviour that the mean, which is what a team plays, does not have. Not in the
    /// paper.
    pub max_log_std: Option<f32>,
    /// Weight of a penalty on the actor's pre-squash means: the loss gains this times the
    /// minibatch mean of the sum of their squares (SAC's original code holds the same term).
    /// A mean deep in the squash's flat tails (a rover's move at its bound) gives every sample
    /// of the noise about the same action, so PPO's advantages cannot tell a shorter step from
    /// a longer one there and the mean never comes back: learned rovers took a step shorter than
    /// 1 on 6 % of their moves, where the `greedy` script's, which stop on the POIs they reach,
    /// take 25 %. The penalty pulls only where the advantages do not push. The default is
    /// 0.1; 0 is no penalty. Not in the paper.
    pub mean_penalty: f32,
    /// Where PPO's exploration noise is added ([`NoiseSpace`]): before the squash (the
    /// paper's) or after it, on the action itself (the default, measured above the other on
    /// `loose`: docs/RESULTS.md). Teams play the squashed mean either way, so bundles and the
    /// agent nodes are unchanged. Not in the paper.
    pub noise: NoiseSpace,
    /// Under `noise = "action"`, how the policy gradient reaches the network's output m
    /// through the squash tanh(m), the Gaussian's centre ([`SquashGradient`]): times tanh's
    /// slope (`tanh`, the exact gradient, the default) or as if the slope were 1
    /// (`straight`). No effect under `"pre-squash"`. Not in the paper.
    #[serde(default)]
    pub squash_gradient: SquashGradient,
}

/// How PPO's gradient passes the squash of the action's centre ([`PpoConfig::squash_gradient`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SquashGradient {
    /// The exact gradient, times tanh's slope 1 - tanh(m)^2: a mean deep in a tail (|m| of 3
    /// gives a slope of 0.01) is all but out of the gradient's reach, however strongly the
    /// advantages ask for a shorter step.
    #[default]
    Tanh,
    /// The straight-through estimator: the gradient in the centre's units passed to m
    /// unchanged (the slope taken as 1), so a saturated move is pulled back at the rate an
    /// unsaturated one is. The sign of each component's gradient is the exact one's (tanh
    /// rises everywhere); the forward pass, the ratio and the clip are unchanged.
    Straight,
}

/// Where PPO's Gaussian noise lies ([`PpoConfig::noise`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NoiseSpace {
    /// u ~ N(m, s) on the network's output m, the action the squash of u: a mean deep in the
    /// squash's tails gives every sample the same action.
    PreSquash,
    /// x ~ N(tanh(m), s) on the squashed mean, in the squash's units [-1, 1], the action x
    /// clamped into [-1, 1] and stretched onto the ranges: a mean at a bound still samples
    /// actions short of it half the time, so the advantages can tell a shorter step from the
    /// bound, and the gradient reaches m through tanh's slope. The log-probability is that of
    /// the unclamped x.
    #[default]
    Action,
}

/// How a slot-reading network reads its slot ([`PpoConfig::slot_encoding`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SlotEncoding {
    /// (k + 1/2) / n, one input ([`crate::SlotIndex::code`]).
    #[default]
    Code,
    /// The slot's cell (a rover's, its pack's) as (x / W, y / H), two inputs.
    Cell,
    /// The same cell read as the move toward it from the own position, two inputs
    /// ([`crate::SlotIndex::offset`]); the cell itself where the observation holds no own
    /// position.
    Offset,
}

impl SlotEncoding {
    /// Whether the slot is read as a cell of the world (as itself or as the move to it).
    pub fn is_cell(self) -> bool {
        matches!(self, SlotEncoding::Cell | SlotEncoding::Offset)
    }
}

/// The source of PPO's gradients ([`PpoConfig::backend`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    #[default]
    Fused,
    Candle,
}

impl Default for PpoConfig {
    fn default() -> Self {
        PpoConfig {
            gamma: 0.99,
            gae_lambda: 0.95,
            clip: 0.2,
            lr: 3e-4,
            epochs: 4,
            minibatch: 256,
            max_grad_norm: 0.5,
            value_coef: 0.5,
            features: crate::mlp::Features::Log1pSensors,
            // Stations read their slot's cell as the move toward it, rovers pass on from what
            // they served, and the means stay off the squash's tails (docs/RESULTS.md).
            slot_input: vec![Species::Comms],
            slot_encoding: SlotEncoding::Offset,
            memory: vec![crate::MemoryFeature::Served],
            scale_rewards: true,
            reward: RewardKind::Increment,
            // docs/LEARNER.md's islands: 4 copies per update. One default for every reader: a
            // training config's `[ppo]` table takes its missing fields from here.
            envs: 4,
            curiosity: 0.0,
            critic_time: false,
            backend: Backend::Fused,
            hidden: crate::policy::DEFAULT_HIDDEN.to_vec(),
            max_log_std: None,
            mean_penalty: 0.1,
            // PPO's noise on the action, so that a move at its bound still samples shorter
            // ones (docs/RESULTS.md).
            noise: NoiseSpace::Action,
            squash_gradient: SquashGradient::Tanh,
        }
    }
}

impl PpoConfig {
    /// The spec of a new policy of species `s` of `scenario` under this config: its feature map,
    /// slot code and memory. Every memory feature reads on every scenario (without the own
    /// position the agent dead-reckons it); under the `"offset"` slot encoding a scenario
    /// whose observation holds no own position reads the cell, as `"cell"` does.
    pub fn new_spec(
        &self,
        scenario: &env_sim::Scenario,
        s: Species,
    ) -> Result<crate::PolicySpec, crate::Error> {
        let slot_input = self.slot_input.contains(&s);
        // The offset is taken from the observed own position; where the scenario observes
        // none, the network reads the cell itself (the spec records which).
        let offset = self.slot_encoding == SlotEncoding::Offset && scenario.observe_position;
        Ok(crate::PolicySpec::for_scenario(scenario, s, &self.hidden)
            .with_features(self.features)
            .with_slot_input(slot_input)
            .with_slot_cell(
                self.slot_encoding
                    .is_cell()
                    .then_some([scenario.world.width, scenario.world.height]),
            )
            // Rovers read their pack's cell: a POI of coupling c needs c of them at once.
            .with_slot_pack(
                (s == Species::Rover && self.slot_encoding.is_cell())
                    .then(|| scenario.max_coupling()),
            )
            .with_slot_offset(slot_input && offset)
            .with_memory(crate::Memory::new(&self.memory, scenario)))
    }

    /// (field, reason) of the first bad value.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let unit = |f: &str, v: f32| {
            if (0.0..=1.0).contains(&v) {
                Ok(())
            } else {
                Err((f.to_string(), format!("{v} is not in [0, 1]")))
            }
        };
        unit("gamma", self.gamma)?;
        unit("gae_lambda", self.gae_lambda)?;
        if !(self.clip > 0.0 && self.clip < 1.0) {
            return Err(("clip".into(), format!("{} is not in (0, 1)", self.clip)));
        }
        if !(self.lr > 0.0 && self.lr.is_finite()) {
            return Err(("lr".into(), format!("{} must be positive", self.lr)));
        }
        for (f, v) in [
            ("epochs", self.epochs),
            ("minibatch", self.minibatch),
            ("envs", self.envs),
        ] {
            if v == 0 {
                return Err((f.into(), "must be at least 1".into()));
            }
        }
        // Written so that NaN is refused too.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(self.max_grad_norm > 0.0) {
            return Err(("max_grad_norm".into(), "must be positive".into()));
        }
        if !(self.curiosity.is_finite() && self.curiosity >= 0.0) {
            return Err((
                "curiosity".into(),
                format!("{} must be a non-negative number", self.curiosity),
            ));
        }
        if let Some(m) = self.max_log_std
            && !(m.is_finite() && (-5.0..=1.0).contains(&m))
        {
            return Err(("max_log_std".into(), format!("{m} is not in [-5, 1]")));
        }
        if !(self.mean_penalty.is_finite() && self.mean_penalty >= 0.0) {
            return Err((
                "mean_penalty".into(),
                format!("{} must be a non-negative number", self.mean_penalty),
            ));
        }
        if self.hidden.is_empty() || self.hidden.contains(&0) {
            return Err((
                "hidden".into(),
                format!("{:?}: needs at least one layer, none empty", self.hidden),
            ));
        }
        Ok(())
    }
}
