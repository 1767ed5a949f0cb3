//! Running a team of frozen policies over an `EnvBatch`: every agent row of every episode is
//! mapped to one policy, and each policy runs over the rows it drives.

use crate::memory::AgentMemory;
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
    /// Per policy, the live rows of the species being acted for; gathered input rows (observation
    /// and slot code) and outputs.
    groups: Vec<Vec<usize>>,
    obs: Vec<f32>,
    act: Vec<f32>,
    /// For each species, the memory of each agent row (for policies that read one; a step-0
    /// observation starts it again).
    memory: PerSpecies<Vec<AgentMemory>>,
}

impl TeamController {
    /// An assignment that leaves its row to someone else: the controller neither acts for it
    /// nor touches its action (a respond island's trained slot).
    pub const NOT_DRIVEN: usize = usize::MAX;

    /// `assignment[s][row]` names the policy of that row (or [`Self::NOT_DRIVEN`]); every
    /// policy must be of the species it drives.
    pub fn new(policies: Vec<Policy>, assignment: PerSpecies<Vec<usize>>) -> TeamController {
        for (s, rows) in assignment.iter() {
            for &p in rows.iter().filter(|&&p| p != Self::NOT_DRIVEN) {
                assert_eq!(policies[p].spec.species, s, "policy {p} drives a {s} row");
            }
        }
        TeamController {
            policies,
            assignment,
            scratch: Scratch::default(),
            groups: Vec::new(),
            obs: Vec::new(),
            act: Vec::new(),
            memory: PerSpecies::from_fn(|_| Vec::new()),
        }
    }

    /// Actions of every row from its own observation alone: a row's action is the same whatever
    /// else is in the batch. Rows are grouped by policy, so that each policy's forward pass runs
    /// over all its rows at once in the blocked kernel.
    pub fn act(&mut self, batch: &EnvBatch, out: &StepOutput, actions: &mut PerSpecies<Vec<f32>>) {
        let groups = &mut self.groups;
        if groups.len() != self.policies.len() {
            groups.resize_with(self.policies.len(), Vec::new);
        }
        for s in Species::ALL {
            for g in groups.iter_mut() {
                g.clear();
            }
            let memory = &mut self.memory[s];
            memory.resize_with(self.assignment[s].len(), AgentMemory::default);
            for (row, &p) in self.assignment[s].iter().enumerate() {
                if p == Self::NOT_DRIVEN {
                    continue;
                }
                if batch.agents(s).active[row] {
                    groups[p].push(row);
                } else {
                    actions[s][row * ACTION_DIM..(row + 1) * ACTION_DIM].fill(0.0);
                }
            }
            for (p, rows) in groups.iter().enumerate() {
                if rows.is_empty() {
                    continue;
                }
                let policy = &self.policies[p];
                self.act.resize(rows.len() * ACTION_DIM, 0.0);
                if policy.spec.reads_beyond_observation() {
                    policy.spec.gather_inputs(
                        batch,
                        out,
                        rows.iter().copied(),
                        memory,
                        &mut self.obs,
                    );
                    policy.act_batch(&self.obs, &mut self.act, &mut self.scratch);
                    policy.spec.record_rows(
                        batch,
                        out,
                        rows.iter().copied(),
                        &mut self.act,
                        memory,
                    );
                } else {
                    // Straight from the observations: no copy of a drone's 903 values per row.
                    let (obs, dim) = (&out.obs[s], batch.obs_dim(s));
                    let picked = rows.iter().map(|&r| &obs[r * dim..(r + 1) * dim]);
                    policy.act_picked(picked, &mut self.act, &mut self.scratch);
                }
                for (j, &row) in rows.iter().enumerate() {
                    actions[s][row * ACTION_DIM..(row + 1) * ACTION_DIM]
                        .copy_from_slice(&self.act[j * ACTION_DIM..(j + 1) * ACTION_DIM]);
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
