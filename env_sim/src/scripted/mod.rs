//! Built-in scripted teams that frame what learning must achieve.
//!
//! - [`RandomTeam`]: uniform actions, the floor.
//! - [`GreedyTeam`]: each agent acts on its own observation vector and its memory of it, exactly
//!   what a learned policy sees, and follows a team plan (stations on distinct cover points,
//!   rovers in packs of the coupling locating what they sense): the bar a learned team must beat.
//! - [`GreedyBasicTeam`]: the first, simpler script on the same information (rovers home on
//!   the quadrant with the most value and park), kept for comparison.
//! - [`OracleTeam`]: sees the whole world and plans; the ceiling learned teams are measured against.
//! - [`MixedTeam`]: each species played by a different controller, to see which species a
//!   learned team loses on.

mod greedy;
mod greedy_basic;
mod mixed;
mod oracle;
mod random;

pub use greedy::{GreedyTeam, cover_cells};
pub use greedy_basic::GreedyBasicTeam;
pub use mixed::MixedTeam;
pub use oracle::OracleTeam;
pub use random::RandomTeam;

use crate::batch::{EnvBatch, StepOutput};
use crate::species::PerSpecies;

/// A team controller for every episode of a batch.
pub trait TeamPolicy {
    /// Called after `EnvBatch::reset`, before the first `act`.
    fn reset(&mut self, batch: &EnvBatch);
    /// Writes the actions for the next step, given the state just produced.
    fn act(&mut self, batch: &EnvBatch, out: &StepOutput, actions: &mut PerSpecies<Vec<f32>>);
}

/// Direction of each quadrant (NE, NW, SW, SE) as a unit vector.
pub(crate) const QUADRANT_DIR: [[f32; 2]; 4] = [
    [
        std::f32::consts::FRAC_1_SQRT_2,
        std::f32::consts::FRAC_1_SQRT_2,
    ],
    [
        -std::f32::consts::FRAC_1_SQRT_2,
        std::f32::consts::FRAC_1_SQRT_2,
    ],
    [
        -std::f32::consts::FRAC_1_SQRT_2,
        -std::f32::consts::FRAC_1_SQRT_2,
    ],
    [
        std::f32::consts::FRAC_1_SQRT_2,
        -std::f32::consts::FRAC_1_SQRT_2,
    ],
];

/// The world's walls as the scripts steer by them.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Walls {
    pub width: f32,
    pub height: f32,
}

impl Walls {
    /// Reverses each component of `heading` that runs into a wall within 2 units of `pos`.
    pub fn bounce(&self, pos: [f32; 2], heading: &mut [f32; 2]) {
        let margin = 2.0;
        if (pos[0] < margin && heading[0] < 0.0)
            || (pos[0] > self.width - margin && heading[0] > 0.0)
        {
            heading[0] = -heading[0];
        }
        if (pos[1] < margin && heading[1] < 0.0)
            || (pos[1] > self.height - margin && heading[1] > 0.0)
        {
            heading[1] = -heading[1];
        }
    }

    /// Where a move from `pos` lands, clamped into the world as the simulator clamps it: how an
    /// agent without a position in its observation dead-reckons.
    pub fn moved(&self, pos: [f32; 2], dx: f32, dy: f32) -> [f32; 2] {
        [
            (pos[0] + dx).clamp(0.0, self.width),
            (pos[1] + dy).clamp(0.0, self.height),
        ]
    }
}

/// The action (dx, dy) that moves along `dir` with up to `speed` on each axis.
pub(crate) fn step_towards(dir: [f32; 2], speed: f32) -> (f32, f32) {
    let m = dir[0].abs().max(dir[1].abs());
    if m < 1e-6 {
        return (0.0, 0.0);
    }
    (dir[0] / m * speed, dir[1] / m * speed)
}

/// Plays every episode of `batch` to the end with `policy`; returns nothing, the batch holds the
/// scores. `on_state` sees every state, state 0 included (for dumps and recordings).
pub fn run_episodes(
    batch: &mut EnvBatch,
    policy: &mut dyn TeamPolicy,
    seeds: &[u64],
    mut on_state: impl FnMut(&EnvBatch),
) -> crate::Result<()> {
    run_episodes_with(batch, policy, seeds, |step| on_state(step.batch))
}

/// One state of a played episode as [`run_episodes_with`] shows it.
pub struct PlayedState<'a> {
    pub batch: &'a EnvBatch,
    /// Observations and dense rewards of this state.
    pub out: &'a StepOutput,
    /// The actions, as the policy wrote them (before clamping), that produced this state; `None`
    /// on state 0.
    pub actions: Option<&'a PerSpecies<Vec<f32>>>,
}

/// [`run_episodes`] that also shows each state's outputs and the actions that led to it, for
/// dumps that a checker can replay rule by rule.
pub fn run_episodes_with(
    batch: &mut EnvBatch,
    policy: &mut dyn TeamPolicy,
    seeds: &[u64],
    mut on_state: impl FnMut(PlayedState<'_>),
) -> crate::Result<()> {
    let mut out = batch.new_output();
    let mut actions = batch.new_actions();
    batch.reset(seeds, &mut out)?;
    policy.reset(batch);
    on_state(PlayedState {
        batch,
        out: &out,
        actions: None,
    });
    while !batch.is_done() {
        policy.act(batch, &out, &mut actions);
        batch.step(&actions, &mut out);
        on_state(PlayedState {
            batch,
            out: &out,
            actions: Some(&actions),
        });
    }
    Ok(())
}
