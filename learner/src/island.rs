//! An island: one species' diversity search (algorithm 1), split as pyribs does into the archive
//! (`archive.rs`), an emitter that proposes candidates (select, mutate, retrain with PPO) and a
//! scheduler (`Island::qd_iterations`) that runs the ask/tell loop.

use crate::archive::{Archive, Entry, Insert};
use crate::config::{EvalSeeds, IslandConfig, IslandStart, Search, TrainConfig};
use crate::descriptor::island_rollout;
use crate::parallel::par_map;
use crate::pca::Pca;
use env_sim::{ACTION_DIM, Scenario, Species};
use policies::{Critic, Noise, Partners, Policy, PolicySpec, PpoTrainer};
use serde::{Deserialize, Serialize};

/// Proposes new policies: a random archived one, mutated; `Candidate::train` retrains it with
/// PPO on the dense reward and rolls it out.
pub struct Emitter<'a> {
    pub cfg: &'a IslandConfig,
}

/// The islands' evaluation seeds start here (the mainland's at 2^48, PPO draws its own).
pub const FIRST_EVAL_SEED: u64 = 1 << 32;

impl Emitter<'_> {
    /// One candidate from `archive`; it trains later (on any thread) from a copy of the island's
    /// critic, with noise forked here, so its result depends only on what this call drew.
    pub fn ask(
        &self,
        archive: &Archive,
        critic: &Option<Critic>,
        noise: &mut Noise,
        eval_seed: u64,
        updates: usize,
    ) -> Candidate {
        let parent = &archive.entries[noise.below(archive.len())].policy;
        let mut child = parent.clone();
        self.cfg.mutation().apply(&mut child, noise);
        Candidate {
            policy: child,
            critic: critic.clone(),
            noise: noise.fork(),
            eval_seed,
            updates,
            respond: None,
        }
    }
}

/// A policy to retrain and evaluate: everything it needs, so that candidates train in parallel,
/// here or elsewhere ([`crate::WorkItem::Candidate`]).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Candidate {
    pub policy: Policy,
    pub critic: Option<Critic>,
    pub noise: Noise,
    pub eval_seed: u64,
    pub updates: usize,
    /// The slot of its species it plays in the partners' team (`islands.respond`), the rest of
    /// that team playing beside it; `None`: the island's own world.
    #[serde(default)]
    pub respond: Option<usize>,
}

/// A trained, evaluated candidate and the critic its training left.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Trained {
    pub entry: Entry,
    pub critic: Critic,
}

impl Candidate {
    /// PPO on the island world, beside `partners` when given, then the evaluation rollouts.
    pub fn train(
        self,
        scenario: &Scenario,
        cfg: &TrainConfig,
        partners: Option<&Partners>,
    ) -> Result<Trained, policies::PpoError> {
        let responding = partners.and_then(|p| {
            self.respond.map(|k| Partners {
                respond: Some(k),
                ..p.clone()
            })
        });
        let partners = responding.as_ref().or(partners);
        let (policy, critic) = if self.updates == 0 {
            // Mutation alone: no trainer (the critic passes through, or a fresh one).
            let mut noise = self.noise;
            let critic = self
                .critic
                .unwrap_or_else(|| Critic::new(&self.policy.spec, cfg.ppo.critic_time, &mut noise));
            (self.policy, critic)
        } else {
            let mut trainer = PpoTrainer::with_partners(
                scenario,
                self.policy,
                self.critic,
                partners,
                cfg.ppo.clone(),
                self.noise,
            )?;
            if cfg.islands.anchor_means {
                let s = trainer.policy().spec.species;
                let anchor = start_means(scenario, s, cfg).map(|b| b.unwrap_or(0.0));
                trainer = trainer.anchor_means(anchor);
            }
            for _ in 0..self.updates {
                trainer.update()?;
            }
            trainer.into_parts()
        };
        let episodes = cfg.islands.eval_episodes;
        let ev = island_rollout(scenario, &policy, cfg, partners, episodes, self.eval_seed);
        Ok(Trained {
            entry: Entry {
                bc: Vec::new(),
                descriptor: ev.descriptor,
                reward: ev.reward,
                policy,
            },
            critic,
        })
    }
}

/// The pre-squash means a new policy of species `s` is set to start from (its output layer's
/// biases), where a config sets one: a station's settle (`islands.settle_bias`) and, under
/// `islands.sustainable_start`, the radius or height that lasts the episode. The others (`None`)
/// keep the initialisation's small bias about 0, each range's middle. Under
/// `islands.anchor_means` also where PPO's mean penalty pulls (0 for the others).
pub(crate) fn start_means(
    scenario: &Scenario,
    s: Species,
    cfg: &TrainConfig,
) -> [Option<f32>; ACTION_DIM] {
    let mut b = [None; ACTION_DIM];
    if s == Species::Comms {
        b[2] = Some(cfg.islands.settle_bias);
    }
    if cfg.islands.sustainable_start
        && let Some(x) = s.sustainable_setting(scenario.start_energy(s), scenario.steps)
    {
        // The pre-squash value u whose squashed action is x: x = lo + (hi - lo) (tanh(u) + 1) / 2.
        let (lo, hi) = (s.action_low()[2], s.action_high()[2]);
        let t = (2.0 * (x - lo) / (hi - lo) - 1.0).clamp(-0.999, 0.999);
        b[2] = Some(t.atanh());
    }
    b
}

/// A policy of `spec` cloned from the `greedy` script's play of its species
/// (`islands.start = "greedy"`), on [`CLONE_EPISODES_PER_TEAM`] episodes of each demonstration
/// team, their seeds drawn from `noise` so that runs of different seeds see different play.
pub(crate) fn greedy_clone(scenario: &Scenario, spec: &PolicySpec, noise: &mut Noise) -> Policy {
    let teams: Vec<_> = (0..CLONE_EPISODES_PER_TEAM)
        .flat_map(|_| policies::demonstration_teams(scenario, spec.species))
        .collect();
    let seed = (noise.uniform() as f64 * 1e9) as u64 + CLONE_SEEDS;
    let mut teacher = env_sim::scripted::GreedyTeam::new(scenario);
    let cfg = policies::CloneConfig::default();
    let (policy, _error) =
        policies::clone_policy(scenario, spec, &mut teacher, &teams, seed, &cfg, noise)
            .expect("the scenario's own teams play");
    policy
}

/// Episodes of each demonstration team a clone learns from. With one, a station's clone fits
/// its rows (squared error 0.008 on `loose`) and misses held-out play (0.20); with six, 0.10.
const CLONE_EPISODES_PER_TEAM: usize = 6;
/// Demonstration episodes are seeded from here up, clear of the islands' evaluation seeds.
const CLONE_SEEDS: u64 = 3_000_000_000;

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
    /// The PPO learner of `islands.search = "learner"`, carried across ecological steps.
    #[serde(default)]
    pub learner: Option<Policy>,
}

impl Island {
    /// P fresh policies (one for comms without QD), evaluated, a PCA fitted on their
    /// trajectories.
    pub fn new(
        scenario: &Scenario,
        s: Species,
        cfg: &TrainConfig,
        mut noise: Noise,
        threads: usize,
    ) -> Island {
        let single =
            s == Species::Comms && !cfg.islands.comms_qd && cfg.islands.search == Search::Qd;
        let n = if single { 1 } else { cfg.islands.population };
        let spec = cfg
            .ppo
            .new_spec(scenario, s)
            .expect("a config checked against its scenario");
        let policies: Vec<Policy> = match cfg.islands.start {
            IslandStart::Fresh => (0..n)
                .map(|_| {
                    let mut p = Policy::new(spec.clone(), &mut noise);
                    let head = p.actor.layers.last_mut().expect("an output layer");
                    for (b, start) in head.b.iter_mut().zip(start_means(scenario, s, cfg)) {
                        *b = start.unwrap_or(*b);
                    }
                    p
                })
                .collect(),
            IslandStart::Greedy => {
                let clone = greedy_clone(scenario, &spec, &mut noise);
                // The clone, then mutated copies of it: the archive's first diversity.
                let mut policies = vec![clone.clone()];
                for _ in 1..n {
                    let mut p = clone.clone();
                    cfg.islands.mutation().apply(&mut p, &mut noise);
                    policies.push(p);
                }
                policies
            }
        };
        let mut island = Island {
            species: s,
            archive: Archive::default(),
            pca: Pca::default(),
            noise,
            critic: None,
            eval_seed: FIRST_EVAL_SEED,
            learner: None,
        };
        let _ = island.replace_population(scenario, policies, cfg, None, threads);
        island
    }

    /// The first of the `eval_episodes` seeds the next evaluation plays: fresh ones each time,
    /// or under `islands.eval_seeds = "common"` the same ones for every evaluation of the run.
    fn next_eval_seeds(&mut self, cfg: &TrainConfig) -> u64 {
        match cfg.islands.eval_seeds {
            EvalSeeds::Fresh => {
                let seed = self.eval_seed;
                self.eval_seed += cfg.islands.eval_episodes as u64;
                seed
            }
            EvalSeeds::Common => FIRST_EVAL_SEED,
        }
    }

    /// Whether this island keeps a single policy trained by PPO alone (the paper's comms).
    fn single(&self, cfg: &TrainConfig) -> bool {
        self.species == Species::Comms && !cfg.islands.comms_qd && cfg.islands.search == Search::Qd
    }

    /// Behaviour refinement: the mainland's policies become the population; the PCA is refitted
    /// on their trajectories and the archive re-projected. Returns the seconds spent on the PCA
    /// (fit and re-projection); the rest is rollouts, spread over `threads`.
    pub fn replace_population(
        &mut self,
        scenario: &Scenario,
        mut policies: Vec<Policy>,
        cfg: &TrainConfig,
        partners: Option<&Partners>,
        threads: usize,
    ) -> f64 {
        // A single-policy island keeps the best team's, which comes first.
        if self.single(cfg) {
            policies.truncate(1);
        }
        let episodes = cfg.islands.eval_episodes;
        let jobs: Vec<(Policy, u64)> = policies
            .into_iter()
            .map(|p| (p, self.next_eval_seeds(cfg)))
            .collect();
        let mut entries: Vec<Entry> = par_map(threads, jobs, |(policy, seed)| {
            let ev = island_rollout(scenario, &policy, cfg, partners, episodes, seed);
            Entry {
                bc: Vec::new(),
                descriptor: ev.descriptor,
                reward: ev.reward,
                policy,
            }
        });
        let t = std::time::Instant::now();
        let rows: Vec<Vec<f32>> = entries.iter().map(|e| e.descriptor.clone()).collect();
        self.pca = Pca::fit(&rows, cfg.islands.pca_components);
        for e in &mut entries {
            e.bc = self.pca.project(&e.descriptor);
        }
        self.archive = Archive { entries };
        self.archive.reproject(&self.pca);
        t.elapsed().as_secs_f64()
    }

    /// The ask of one ecological step's J QD iterations, all at once (pyribs' batch ask): J
    /// candidates, or for a single-policy island its one policy with J x K PPO updates.
    pub fn ask(&mut self, cfg: &TrainConfig) -> Vec<Candidate> {
        let i = &cfg.islands;
        if i.search == Search::Learner {
            // The learner goes on from where it stopped; the first one starts from the best
            // policy of the population.
            let policy = self.learner.clone().unwrap_or_else(|| {
                self.archive
                    .entries
                    .iter()
                    .max_by(|a, b| a.reward.total_cmp(&b.reward))
                    .expect("a population")
                    .policy
                    .clone()
            });
            let seed = self.next_eval_seeds(cfg);
            return vec![Candidate {
                policy,
                critic: self.critic.clone(),
                noise: self.noise.fork(),
                eval_seed: seed,
                updates: i.qd_iterations * i.ppo_updates,
                respond: None,
            }];
        }
        if self.single(cfg) {
            let seed = self.next_eval_seeds(cfg);
            return vec![Candidate {
                policy: self.archive.entries[0].policy.clone(),
                critic: self.critic.clone(),
                noise: self.noise.fork(),
                eval_seed: seed,
                updates: i.qd_iterations * i.ppo_updates,
                respond: None,
            }];
        }
        let emitter = Emitter { cfg: i };
        let updates = if self.species == Species::Comms {
            i.comms_ppo_updates
        } else {
            i.ppo_updates
        };
        (0..i.qd_iterations)
            .map(|_| {
                let seed = self.next_eval_seeds(cfg);
                emitter.ask(&self.archive, &self.critic, &mut self.noise, seed, updates)
            })
            .collect()
    }

    /// The tell: candidates inserted in the order they were asked. The island keeps the critic
    /// of the candidate with the highest agent reward (the first on a tie).
    pub fn tell(&mut self, trained: Vec<Trained>, cfg: &TrainConfig) -> QdReport {
        let mut report = QdReport::default();
        let mut best: Option<(f64, Critic)> = None;
        for t in trained {
            if best.as_ref().is_none_or(|(r, _)| t.entry.reward > *r) {
                best = Some((t.entry.reward, t.critic));
            }
            let mut entry = t.entry;
            entry.bc = self.pca.project(&entry.descriptor);
            if cfg.islands.search == Search::Learner {
                // Migration into the population: the learner takes the place of the member
                // with the lowest agent reward.
                self.learner = Some(entry.policy.clone());
                let entries = &mut self.archive.entries;
                if entries.len() < cfg.islands.population {
                    entries.push(entry);
                    report.added += 1;
                } else if let Some(worst) = (0..entries.len())
                    .min_by(|&a, &b| entries[a].reward.total_cmp(&entries[b].reward))
                {
                    entries[worst] = entry;
                    report.replaced += 1;
                }
                continue;
            }
            if self.single(cfg) {
                self.archive.entries[0] = entry;
                report.replaced += 1;
                continue;
            }
            match self
                .archive
                .insert(entry, cfg.islands.lambda, cfg.islands.max_archive)
            {
                Insert::Added => report.added += 1,
                Insert::Replaced(_) => report.replaced += 1,
                Insert::Rejected => report.rejected += 1,
            }
        }
        if let Some((_, c)) = best {
            self.critic = Some(c);
        }
        report
    }

    /// J QD iterations on this island alone: ask, train each candidate, tell.
    pub fn qd_iterations(
        &mut self,
        scenario: &Scenario,
        cfg: &TrainConfig,
        threads: usize,
    ) -> Result<QdReport, policies::PpoError> {
        let candidates = self.ask(cfg);
        let trained = par_map(threads, candidates, |c| c.train(scenario, cfg, None))
            .into_iter()
            .collect::<Result<Vec<_>, _>>()?;
        Ok(self.tell(trained, cfg))
    }

    pub fn population(&self) -> Vec<&Policy> {
        self.archive.policies().collect()
    }

    /// What the mainland's migration brings into its teams: the learner itself when there is
    /// one (MERL's migration of the gradient learner), otherwise any policy of the population.
    pub fn migrants(&self) -> Vec<&Policy> {
        match &self.learner {
            Some(l) => vec![l],
            None => self.population(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// By hand on `loose` (60 steps): a rover's sustainable radius is (150 / 60 - 0.3 x 2
    /// sqrt 2) / 0.5 = 3.30294, whose pre-squash value on [3, 10] is atanh(2 x 0.30294 / 7 - 1)
    /// = -1.54794; a drone's height (100 / 60 - 0.84853) / 0.4 = 2.04535 on [1, 3], atanh
    /// 0.04535 = 0.04538; a station's settle is `settle_bias`. The moves are left to the
    /// initialisation; without `sustainable_start` so are the radius and height. Fresh island
    /// policies carry these biases, and the anchor `anchor_means` hands PPO reads 0 where none.
    #[test]
    fn the_start_means_by_hand() {
        let scenario = Scenario::load("loose").unwrap();
        let cfg = TrainConfig::default();
        let near = |a: Option<f32>, b: f32| (a.unwrap() - b).abs() < 1e-4;
        let rover = start_means(&scenario, Species::Rover, &cfg);
        assert!(rover[0].is_none() && rover[1].is_none());
        assert!(near(rover[2], -1.54794), "{rover:?}");
        assert!(near(
            start_means(&scenario, Species::Drone, &cfg)[2],
            0.04538
        ));
        assert_eq!(
            start_means(&scenario, Species::Comms, &cfg),
            [None, None, Some(-0.75)]
        );
        let mut plain = cfg.clone();
        plain.islands.sustainable_start = false;
        assert_eq!(
            start_means(&scenario, Species::Rover, &plain),
            [None; ACTION_DIM]
        );

        let island = Island::new(&scenario, Species::Rover, &cfg, Noise::new(2), 1);
        assert!(!island.archive.is_empty());
        for e in &island.archive.entries {
            let head = e.policy.actor.layers.last().unwrap();
            assert!(near(Some(head.b[2]), -1.54794));
            assert!(head.b[0] != 0.0 && head.b[0].abs() < 1.0);
        }
    }
}
