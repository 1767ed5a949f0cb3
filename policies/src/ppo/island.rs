//! The island world of a species: [`island_team`] (how many agents it plays there),
//! [`island_batch`] (the batch of copies PPO rolls out, with frozen [`Partners`] for the other
//! species when a team's are given) and a policy's score on it ([`evaluate_dense`],
//! [`evaluate_reward`]). Apart from the trainer because the learner builds and scores island
//! worlds without one (behaviour descriptors, the islands' evaluations).

use crate::Error;
use crate::mlp::Scratch;
use crate::policy::Policy;
use crate::team::TeamController;
use env_sim::{ACTION_DIM, EnvBatch, PerSpecies, RewardKind, Scenario, Species, TeamSpec};

/// The island world of a species: the scenario's POIs, that species alone, as many agents as it
/// has in the default team (at least 4).
pub fn island_team(scenario: &Scenario, s: Species) -> TeamSpec {
    TeamSpec::only(s, scenario.team.count(s).max(4))
}

/// Fixed teammates on an island: the other species of a team, driven by frozen policies, so a
/// species can learn in the world its team will make (beyond the paper, whose islands hold one
/// species alone).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Partners {
    pub policies: Vec<Policy>,
    /// For each species, the policy index of each slot, in agent order. The trained species'
    /// own slots are not used, unless `respond` names one.
    pub slots: PerSpecies<Vec<usize>>,
    /// Slot k of the trained species, the one the trained policy plays (`islands.respond`): the
    /// island is then the partners' whole team, the trained species' other slots played by
    /// their own policies too, so that a policy learns one member's job beside the rest of its
    /// species in that team (a best response) rather than the job of every member at once.
    /// `None`: the trained species' agents are all the trained policy's.
    #[serde(default)]
    pub respond: Option<usize>,
}

impl Partners {
    /// The slot the trained policy of species `s` plays in a respond island, if this is one
    /// (the partners' team has that slot).
    pub fn responding(&self, s: Species) -> Option<usize> {
        self.respond.filter(|&k| k < self.slots[s].len())
    }
}

/// Whether row `r` of species `s` of an island batch is the trained policy's: every row but the
/// partners' own in a respond island.
pub fn trained_row(batch: &EnvBatch, s: Species, r: usize, partners: Option<&Partners>) -> bool {
    match partners.and_then(|p| p.responding(s)) {
        Some(k) => crate::policy::SlotIndex::of_row(batch, s, r).index == k,
        None => true,
    }
}

/// `episodes` copies of species `s`'s island world (the scenario's first stage) writing
/// `reward`: the species alone, as many as the scenario's default team has (at least 4), with
/// `partners`' other species beside it when given. A species whose policy reads its slot
/// (`slot_input`) plays as many agents as the partners' team has of it, if any, so that it
/// trains on the slot codes it will see in that team. Under the increment reward a world without
/// comms captures without them: a rover island alone has none, and what a rover's capture is
/// worth to a team is then the mainland's question.
pub fn island_batch(
    scenario: &Scenario,
    s: Species,
    slot_input: bool,
    reward: RewardKind,
    episodes: usize,
    partners: Option<&Partners>,
) -> Result<(EnvBatch, Option<TeamController>), Error> {
    let mut world = scenario.stage(0).map_err(Error::IslandStage)?;
    let respond = partners.and_then(|p| p.responding(s));
    let own = match partners {
        Some(p) if (slot_input || respond.is_some()) && !p.slots[s].is_empty() => p.slots[s].len(),
        _ => island_team(&world, s).count(s),
    };
    let count = |x: Species| match partners {
        _ if x == s => own,
        Some(p) => p.slots[x].len(),
        None => 0,
    };
    let team = TeamSpec::new(
        count(Species::Rover),
        count(Species::Drone),
        count(Species::Comms),
    );
    if reward.is_increment() && team.comms == 0 {
        world.require_comms = false;
    }
    let mut batch = EnvBatch::uniform(&world, team, episodes)?;
    batch.set_reward(reward);
    let controller = partners.map(|p| {
        let assignment = PerSpecies::from_fn(|x| {
            if x == s {
                // In a respond island the partners play the species' other slots; the trained
                // slot is left to the trained policy.
                match respond {
                    Some(k) => (0..episodes)
                        .flat_map(|_| {
                            p.slots[x].iter().enumerate().map(move |(j, &q)| {
                                if j == k {
                                    TeamController::NOT_DRIVEN
                                } else {
                                    q
                                }
                            })
                        })
                        .collect(),
                    None => Vec::new(),
                }
            } else {
                (0..episodes)
                    .flat_map(|_| p.slots[x].iter().copied())
                    .collect()
            }
        });
        TeamController::new(p.policies.clone(), assignment)
    });
    Ok((batch, controller))
}

/// Mean reward (`reward`) per agent and step of `policy` on its island, with deterministic
/// actions, over `episodes` episodes from `seed`: the island's "agent reward" of a policy.
pub fn evaluate_dense(
    scenario: &Scenario,
    policy: &Policy,
    episodes: usize,
    seed: u64,
) -> Result<f64, Error> {
    evaluate_reward(scenario, policy, RewardKind::Dense, episodes, seed)
}

pub fn evaluate_reward(
    scenario: &Scenario,
    policy: &Policy,
    reward: RewardKind,
    episodes: usize,
    seed: u64,
) -> Result<f64, Error> {
    let s = policy.spec.species;
    let (mut batch, _) = island_batch(scenario, s, policy.spec.slot_input, reward, episodes, None)?;
    let mut out = batch.new_output();
    let mut actions = batch.new_actions();
    let seeds: Vec<u64> = (0..episodes as u64).map(|i| seed + i).collect();
    batch.reset(&seeds, &mut out)?;
    let mut scratch = Scratch::default();
    let rows = batch.agent_count(s);
    let mut sum = 0.0f64;
    let mut memory = Vec::new();
    while !batch.is_done() {
        policy.act_all(&batch, &out, &mut memory, &mut actions[s], &mut scratch);
        for r in 0..rows {
            if !batch.agents(s).active[r] {
                actions[s][r * ACTION_DIM..(r + 1) * ACTION_DIM].fill(0.0);
            }
        }
        batch.step(&actions, &mut out);
        sum += out.reward[s].iter().map(|&r| r as f64).sum::<f64>();
    }
    Ok(sum / (rows * batch.scenario().steps as usize) as f64)
}
