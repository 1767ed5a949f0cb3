//! Running a team of frozen policies over an `EnvBatch`: every agent row of every episode is
//! mapped to one policy, and each policy runs over the rows it drives.

use crate::mlp::Scratch;
use crate::policy::Policy;
use env_sim::scripted::TeamPolicy;
use env_sim::{ACTION_DIM, EnvBatch, PerSpecies, Species, StepOutput};

/// Deterministic (mean) actions of many policies over one batch.
pub struct TeamController {
    pub policies: Vec<Policy>,
    /// For each species, the policy index of each agent row of the batch.
    pub assignment: PerSpecies<Vec<usize>>,
    scratch: Scratch,
}

impl TeamController {
    /// `assignment[s][row]` names the policy of that row; every policy must be of the species it
    /// drives.
    pub fn new(policies: Vec<Policy>, assignment: PerSpecies<Vec<usize>>) -> TeamController {
        for (s, rows) in assignment.iter() {
            for &p in rows {
                assert_eq!(policies[p].spec.species, s, "policy {p} drives a {s} row");
            }
        }
        TeamController {
            policies,
            assignment,
            scratch: Scratch::default(),
        }
    }

    /// Actions of every row from its own observation alone: a row's action is the same whatever
    /// else is in the batch.
    pub fn act(&mut self, batch: &EnvBatch, out: &StepOutput, actions: &mut PerSpecies<Vec<f32>>) {
        for s in Species::ALL {
            let dim = batch.obs_dim(s);
            for (row, &p) in self.assignment[s].iter().enumerate() {
                let policy = &self.policies[p];
                let obs = &out.obs[s][row * dim..(row + 1) * dim];
                let act = &mut actions[s][row * ACTION_DIM..(row + 1) * ACTION_DIM];
                if batch.agents(s).active[row] {
                    policy.act_batch(obs, act, &mut self.scratch);
                } else {
                    act.fill(0.0);
                }
            }
        }
    }
}

impl TeamPolicy for TeamController {
    fn reset(&mut self, batch: &EnvBatch) {
        for s in Species::ALL {
            assert_eq!(self.assignment[s].len(), batch.agent_count(s), "{s} rows");
        }
    }

    fn act(&mut self, batch: &EnvBatch, out: &StepOutput, actions: &mut PerSpecies<Vec<f32>>) {
        TeamController::act(self, batch, out, actions);
    }
}
