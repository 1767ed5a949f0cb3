//! An island: one species' diversity search (algorithm 1), split as pyribs does into the archive
//! (`archive.rs`), an emitter that proposes candidates (select, mutate, retrain with PPO) and a
//! scheduler (`Island::qd_iterations`) that runs the ask/tell loop.

use crate::archive::{Archive, Entry, Insert};
use crate::config::{IslandConfig, TrainConfig};
use crate::descriptor::island_rollout;
use crate::pca::Pca;
use env_sim::{Scenario, Species};
use policies::operators::mutate;
use policies::policy::PolicySpec;
use policies::{Critic, Noise, Policy, PpoConfig, PpoTrainer};
use serde::{Deserialize, Serialize};

/// Proposes new policies: a random archived one, mutated, retrained with PPO on the dense reward.
pub struct Emitter<'a> {
    pub cfg: &'a IslandConfig,
    pub ppo: &'a PpoConfig,
}

impl Emitter<'_> {
    /// `critic` is the island's value function: shared by every candidate, so that K updates
    /// start from a trained baseline instead of a random one, and carried on to the next ask.
    pub fn ask(
        &self,
        scenario: &Scenario,
        archive: &Archive,
        critic: &mut Option<Critic>,
        noise: &mut Noise,
    ) -> Result<Policy, policies::ppo::PpoError> {
        let parent = &archive.entries[noise.below(archive.len())].policy;
        let mut child = parent.clone();
        mutate(
            &mut child,
            self.cfg.mutation_prob,
            self.cfg.mutation_sigma,
            noise,
        );
        train(
            scenario,
            child,
            critic,
            self.ppo,
            self.cfg.ppo_updates,
            noise,
        )
    }
}

fn train(
    scenario: &Scenario,
    policy: Policy,
    critic: &mut Option<Critic>,
    ppo: &PpoConfig,
    updates: usize,
    noise: &mut Noise,
) -> Result<Policy, policies::ppo::PpoError> {
    let mut trainer =
        PpoTrainer::with_policy(scenario, policy, critic.take(), ppo.clone(), noise.fork())?;
    for _ in 0..updates {
        trainer.update()?;
    }
    let (policy, trained) = trainer.into_parts();
    *critic = Some(trained);
    Ok(policy)
}

/// What one ecological step's QD iterations did on an island.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct QdReport {
    pub added: usize,
    pub replaced: usize,
    pub rejected: usize,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Island {
    pub species: Species,
    pub archive: Archive,
    pub pca: Pca,
    pub noise: Noise,
    /// The species' value function, trained on by every retraining.
    pub critic: Option<Critic>,
    /// Seeds of evaluation rollouts, advanced so each evaluation sees fresh episodes.
    pub eval_seed: u64,
}

impl Island {
    /// P fresh policies, evaluated, a PCA fitted on their trajectories.
    pub fn new(scenario: &Scenario, s: Species, cfg: &TrainConfig, mut noise: Noise) -> Island {
        let n = if s == Species::Comms {
            1
        } else {
            cfg.islands.population
        };
        let spec = PolicySpec::for_scenario(scenario, s, &cfg.ppo.hidden);
        let policies: Vec<Policy> = (0..n)
            .map(|_| Policy::new(spec.clone(), &mut noise))
            .collect();
        let mut island = Island {
            species: s,
            archive: Archive::default(),
            pca: Pca::default(),
            noise,
            critic: None,
            eval_seed: 1 << 32,
        };
        let _ = island.replace_population(scenario, policies, &cfg.islands);
        island
    }

    fn evaluate(&mut self, scenario: &Scenario, policy: Policy, cfg: &IslandConfig) -> Entry {
        let ev = island_rollout(scenario, &policy, cfg.eval_episodes, self.eval_seed);
        self.eval_seed += cfg.eval_episodes as u64;
        Entry {
            bc: self.pca.project(&ev.descriptor),
            descriptor: ev.descriptor,
            reward: ev.reward,
            policy,
        }
    }

    /// Behaviour refinement: the mainland's policies become the population; the PCA is refitted
    /// on their trajectories and the archive re-projected. Returns the seconds spent on the PCA
    /// (fit and re-projection); the rest is rollouts.
    pub fn replace_population(
        &mut self,
        scenario: &Scenario,
        mut policies: Vec<Policy>,
        cfg: &IslandConfig,
    ) -> f64 {
        // Comms keep one policy (no QD): the best team's, which comes first.
        if self.species == Species::Comms {
            policies.truncate(1);
        }
        let entries: Vec<Entry> = policies
            .into_iter()
            .map(|p| self.evaluate(scenario, p, cfg))
            .collect();
        let t = std::time::Instant::now();
        let rows: Vec<Vec<f32>> = entries.iter().map(|e| e.descriptor.clone()).collect();
        self.pca = Pca::fit(&rows, cfg.pca_components);
        self.archive = Archive { entries };
        self.archive.reproject(&self.pca);
        t.elapsed().as_secs_f64()
    }

    /// J QD iterations (the ask/tell loop); comms, which do no QD, get J x K PPO updates of their
    /// one policy instead.
    pub fn qd_iterations(
        &mut self,
        scenario: &Scenario,
        cfg: &TrainConfig,
    ) -> Result<QdReport, policies::ppo::PpoError> {
        let mut report = QdReport::default();
        if self.species == Species::Comms {
            let updates = cfg.islands.qd_iterations * cfg.islands.ppo_updates;
            let policy = self.archive.entries[0].policy.clone();
            let trained = train(
                scenario,
                policy,
                &mut self.critic,
                &cfg.ppo,
                updates,
                &mut self.noise,
            )?;
            let entry = self.evaluate(scenario, trained, &cfg.islands);
            self.archive.entries[0] = entry;
            report.replaced = 1;
            return Ok(report);
        }
        let emitter = Emitter {
            cfg: &cfg.islands,
            ppo: &cfg.ppo,
        };
        for _ in 0..cfg.islands.qd_iterations {
            let candidate =
                emitter.ask(scenario, &self.archive, &mut self.critic, &mut self.noise)?;
            let entry = self.evaluate(scenario, candidate, &cfg.islands);
            match self
                .archive
                .insert(entry, cfg.islands.lambda, cfg.islands.max_archive)
            {
                Insert::Added => report.added += 1,
                Insert::Replaced(_) => report.replaced += 1,
                Insert::Rejected => report.rejected += 1,
            }
        }
        Ok(report)
    }

    pub fn population(&self) -> Vec<&Policy> {
        self.archive.policies().collect()
    }
}
