//! A team whose species are played by different controllers: learned rovers beside scripted
//! stations, say. It answers "which species does a learned team lose on?" one swap at a time.

use super::TeamPolicy;
use crate::batch::{EnvBatch, StepOutput};
use crate::species::{PerSpecies, Species};

/// Each species' actions come from one of `members`; every member sees every state, so a
/// controller with memory (the greedy team's located POIs) keeps it whatever it plays.
pub struct MixedTeam {
    members: Vec<Box<dyn TeamPolicy>>,
    /// Index into `members` per species.
    source: PerSpecies<usize>,
    scratch: Vec<PerSpecies<Vec<f32>>>,
}

impl MixedTeam {
    /// `source[s]` indexes `members`; a member that plays no species is refused, as is an
    /// index past the end.
    pub fn new(members: Vec<Box<dyn TeamPolicy>>, source: PerSpecies<usize>) -> Self {
        for (s, &m) in source.iter() {
            assert!(
                m < members.len(),
                "{s} is played by member {m} of {}",
                members.len()
            );
        }
        for m in 0..members.len() {
            assert!(
                source.iter().any(|(_, &k)| k == m),
                "member {m} plays no species"
            );
        }
        MixedTeam {
            members,
            source,
            scratch: Vec::new(),
        }
    }
}

impl TeamPolicy for MixedTeam {
    fn reset(&mut self, batch: &EnvBatch) {
        for m in &mut self.members {
            m.reset(batch);
        }
        self.scratch = (0..self.members.len())
            .map(|_| batch.new_actions())
            .collect();
    }

    fn act(&mut self, batch: &EnvBatch, out: &StepOutput, actions: &mut PerSpecies<Vec<f32>>) {
        for (m, buf) in self.members.iter_mut().zip(&mut self.scratch) {
            m.act(batch, out, buf);
        }
        for s in Species::ALL {
            let from = &self.scratch[self.source[s]][s];
            actions[s].copy_from_slice(from);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scripted::{GreedyTeam, RandomTeam, run_episodes};
    use crate::{EnvBatch, Scenario};

    fn play(policy: &mut dyn TeamPolicy) -> Vec<f64> {
        let scenario = Scenario::load("loose").unwrap();
        let mut batch = EnvBatch::uniform(&scenario, scenario.team, 3).unwrap();
        run_episodes(&mut batch, policy, &[11, 12, 13], |_| {}).unwrap();
        (0..3)
            .map(|e| batch.episode_score(e).team_fitness)
            .collect()
    }

    #[test]
    fn one_member_for_every_species_is_that_member() {
        let scenario = Scenario::load("loose").unwrap();
        let alone = play(&mut GreedyTeam::new(&scenario));
        let mut mixed = MixedTeam::new(
            vec![Box::new(GreedyTeam::new(&scenario))],
            PerSpecies([0, 0, 0]),
        );
        assert_eq!(play(&mut mixed), alone);
    }

    #[test]
    fn each_species_takes_its_members_actions() {
        let scenario = Scenario::load("loose").unwrap();
        let mut batch = EnvBatch::uniform(&scenario, scenario.team, 2).unwrap();
        let mut out = batch.new_output();
        batch.reset(&[1, 2], &mut out).unwrap();
        let mut greedy = GreedyTeam::new(&scenario);
        let mut random = RandomTeam::new(7);
        let mut mixed = MixedTeam::new(
            vec![
                Box::new(GreedyTeam::new(&scenario)),
                Box::new(RandomTeam::new(7)),
            ],
            PerSpecies([1, 0, 1]),
        );
        greedy.reset(&batch);
        random.reset(&batch);
        mixed.reset(&batch);
        let (mut g, mut r, mut m) = (
            batch.new_actions(),
            batch.new_actions(),
            batch.new_actions(),
        );
        greedy.act(&batch, &out, &mut g);
        random.act(&batch, &out, &mut r);
        mixed.act(&batch, &out, &mut m);
        assert_eq!(m[Species::Rover], r[Species::Rover]);
        assert_eq!(m[Species::Drone], g[Species::Drone]);
        assert_eq!(m[Species::Comms], r[Species::Comms]);
        assert_ne!(g[Species::Rover], r[Species::Rover]);
    }
}
