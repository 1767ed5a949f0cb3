//! The whole of MCAA: islands, mainland, team balancing and refinement, one ecological step at a
//! time, with metrics and atomic checkpoints.

use crate::balance::TeamBalance;
use crate::config::{BalanceRule, Composition, Leaders, SpeciesFitness, TrainConfig};
use crate::island::{Island, QdReport};
use crate::leaders;
use crate::mainland::{KeptTeam, MainlandOutcome, TeamSnapshot, evolve_on};
use crate::parallel::{available_threads, par_map};
use crate::work::{Executor, WorkContext, WorkError, WorkItem, WorkResult};
use env_sim::{PerSpecies, Scenario, Species};
use policies::{Noise, Partners, Policy, TeamBundle};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;

/// One row per ecological step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    pub iteration: usize,
    /// 1-based stage of a staged scenario.
    pub stage: usize,
    pub best_team_fitness: f64,
    pub mean_team_fitness: f64,
    /// Fraction of POIs the step's best team visited.
    pub pois_visited: f64,
    /// The step's best team re-scored on held-out seeds (never trained on).
    pub validation_fitness: f64,
    pub validation_visited: f64,
    /// The team exported so far, scored on the fresh export episodes.
    pub export_fitness: f64,
    pub export_visited: f64,
    pub mu_rover: f64,
    pub mu_drone: f64,
    pub mu_comms: f64,
    /// Archive sizes after the step's QD iterations (P plus what QD added).
    pub archive_rover: usize,
    pub archive_drone: usize,
    pub archive_comms: usize,
    /// Behaviour-space coverage then: occupied cells of side lambda in the first two components.
    pub coverage_rover: usize,
    pub coverage_drone: usize,
    /// The best agent reward (mean reward per agent and step on the island, in the reward the
    /// islands train on) in each archive after QD: what the islands' learning reaches.
    #[serde(default)]
    pub island_reward_rover: f64,
    #[serde(default)]
    pub island_reward_drone: f64,
    #[serde(default)]
    pub island_reward_comms: f64,
    pub species_fitness_rover: f64,
    pub species_fitness_drone: f64,
    pub species_fitness_comms: f64,
    /// Best team fitness of the first and last mainland generation of the step.
    pub first_generation_best: f64,
    pub last_generation_best: f64,
    pub island_seconds: f64,
    pub mainland_seconds: f64,
    /// Refinement: the returned policies' island rollouts and the PCA refits.
    pub refine_seconds: f64,
    /// The part of `refine_seconds` spent fitting PCAs and re-projecting archives.
    pub pca_seconds: f64,
    /// The whole ecological step, validation and export scoring included.
    #[serde(default)]
    pub step_seconds: f64,
    /// Wall-clock seconds since the run started, across resumes.
    pub seconds: f64,
}

/// Which phase a step is in, for progress displays.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    Island(Species),
    Mainland,
    Refine,
}

/// The islands after QD, for the step's metrics: per island its archive's size and coverage,
/// and its best agent reward.
struct IslandSummary {
    archive: Vec<(usize, usize)>,
    reward: Vec<f64>,
    /// The partners' team with one slot taken by a respond candidate (`islands.respond`), for
    /// the mainland to try.
    responses: Vec<KeptTeam>,
}

/// Where a step's wall time went, seconds.
struct StepSeconds {
    island: f64,
    mainland: f64,
    refine: f64,
    pca: f64,
    step: f64,
}

/// The learner's errors under their first name.
pub type TrainError = crate::Error;

/// Seeds of the held-out validation episodes: far from every training seed (islands count from
/// 2^32, the mainland from 2^48, PPO draws its own).
pub const VALIDATION_SEED: u64 = 0xA11D_0000_0000_0000;
/// Seeds of the export episodes, on which only the run's few best validated teams are scored.
pub const EXPORT_SEED: u64 = 0xE8B0_0000_0000_0000;
/// How many of the run's best teams compete for export (`mainland.leaders`).
pub const LEADERS: usize = 4;

/// The checkpoint format this build writes and reads. Version 2 added the options beyond the
/// paper; a version-1 checkpoint would resume under their new defaults, a different algorithm
/// from the one it started with, so it is refused. Version 3 added `mainland.ranking`: a version-2
/// checkpoint is read with the ranking it ran under, `mean`, whatever its config says (the
/// builds between the option and this version wrote the field), and resumes as it started.
pub const CHECKPOINT_VERSION: u32 = 3;

fn first_checkpoint_version() -> u32 {
    1
}

/// Test hook, the name of an environment variable: `MCAA_FAULT_CHECKPOINT=POINT[:N]` makes this
/// process's Nth [`Mcaa::save_checkpoint`] (default the first) simulate a crash at POINT, by
/// `std::process::abort` (no unwinding, nothing cleaned up, as a SIGKILL or a power cut would):
///
/// - `partial`: half the temporary file written, the checkpoint not yet replaced;
/// - `before-rename`: the temporary file complete and synced, not yet renamed;
/// - `after-rename`: the new checkpoint in place, nothing after it (metrics, bundle) written.
///
/// A kill from outside almost never lands inside the write; the command-line tests land it at
/// each of these points and check the run resumes as if nothing had happened. Unset, it costs
/// nothing; an unknown POINT is refused, so that a misspelt hook cannot pass for a survived crash.
pub const FAULT_CHECKPOINT: &str = "MCAA_FAULT_CHECKPOINT";

/// Where [`FAULT_CHECKPOINT`] crashes a checkpoint write.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum CheckpointFault {
    Partial,
    BeforeRename,
    AfterRename,
}

/// Checkpoint writes of this process so far, to find the Nth.
static CHECKPOINT_WRITES: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

impl CheckpointFault {
    /// The fault this write is to simulate, if [`FAULT_CHECKPOINT`] names it. Counts the write.
    /// An unknown value is returned as the error.
    fn from_env() -> Result<Option<CheckpointFault>, String> {
        let nth = CHECKPOINT_WRITES.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
        let Ok(value) = std::env::var(FAULT_CHECKPOINT) else {
            return Ok(None);
        };
        let refused = || value.clone();
        let (point, at) = match value.split_once(':') {
            Some((p, n)) => (p, n.parse::<usize>().map_err(|_| refused())?),
            None => (value.as_str(), 1),
        };
        let fault = match point {
            "partial" => CheckpointFault::Partial,
            "before-rename" => CheckpointFault::BeforeRename,
            "after-rename" => CheckpointFault::AfterRename,
            _ => return Err(refused()),
        };
        Ok((nth == at).then_some(fault))
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct BestTeam {
    pub team: TeamSnapshot,
    /// Team fitness on the validation episodes.
    pub validation: f64,
    /// Team fitness and POIs visited on the export episodes.
    #[serde(default)]
    pub export: f64,
    #[serde(default)]
    pub export_visited: f64,
}

impl BestTeam {
    /// What the leaders are ranked by: the validation score, or the mean over the `nv`
    /// validation and `ne` export episodes together (`pooled`: episode-weighted, so 80
    /// episodes' evidence rather than 16's).
    pub fn rank(&self, leaders: Leaders, nv: usize, ne: usize) -> f64 {
        match leaders {
            Leaders::Validation => self.validation,
            Leaders::Pooled => {
                (self.validation * nv as f64 + self.export * ne as f64) / (nv + ne) as f64
            }
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Mcaa {
    /// [`CHECKPOINT_VERSION`] when written; absent in the first version's checkpoints.
    #[serde(default = "first_checkpoint_version")]
    pub format_version: u32,
    pub scenario: Scenario,
    pub cfg: TrainConfig,
    pub seed: u64,
    pub iteration: usize,
    pub balance: TeamBalance,
    pub islands: Vec<Island>,
    pub noise: Noise,
    pub mainland_seed: u64,
    /// The team to export, of the current stage's best few (`leaders`, kept as
    /// `mainland.leaders` says).
    pub best: Option<BestTeam>,
    #[serde(default)]
    pub leaders: Vec<BestTeam>,
    /// Elite teams carried to the next ecological step.
    #[serde(default)]
    pub kept: Vec<KeptTeam>,
    /// The last step's best team, whose other species partner each island (`islands.partners`).
    #[serde(default)]
    pub partners: Option<TeamSnapshot>,
    /// Threads to compute on; results do not depend on it, so it is not part of the state.
    #[serde(skip, default = "available_threads")]
    pub threads: usize,
    pub history: Vec<Metrics>,
    pub elapsed: f64,
    pub run_id: String,
}

impl Metrics {
    /// Zeroes the wall-clock fields, which no seed fixes.
    pub fn zero_wall_clock(&mut self) {
        self.island_seconds = 0.0;
        self.mainland_seconds = 0.0;
        self.refine_seconds = 0.0;
        self.pca_seconds = 0.0;
        self.step_seconds = 0.0;
        self.seconds = 0.0;
    }
}

impl Mcaa {
    /// A fresh run on `threads` threads (results are the same for any count).
    pub fn new(
        scenario: &Scenario,
        cfg: TrainConfig,
        seed: u64,
        threads: usize,
    ) -> Result<Mcaa, TrainError> {
        cfg.validate()
            .map_err(|(field, reason)| TrainError::Config { field, reason })?;
        let mut noise = Noise::new(seed);
        let stage0 = scenario.stage(0)?;
        let forks: Vec<(Species, Noise)> =
            Species::ALL.iter().map(|&s| (s, noise.fork())).collect();
        let islands = par_map(threads, forks, |(s, n)| Island::new(&stage0, s, &cfg, n, 1));
        let balance = match cfg.balance.initial_mu {
            Some(mu) => TeamBalance::from_mu(&mu),
            None => TeamBalance::uniform(3),
        };
        Ok(Mcaa {
            format_version: CHECKPOINT_VERSION,
            scenario: scenario.clone(),
            cfg,
            seed,
            iteration: 0,
            balance,
            islands,
            noise,
            mainland_seed: 1 << 48,
            best: None,
            leaders: Vec::new(),
            kept: Vec::new(),
            partners: None,
            threads: threads.max(1),
            history: Vec::new(),
            elapsed: 0.0,
            run_id: format!("mcaa-{}-seed{seed}", scenario.name),
        })
    }

    /// The run with its wall-clock readings zeroed (`elapsed`, and each step's seconds): what
    /// a seeded run must reproduce bit for bit, whatever its threads, executor or machine, and
    /// what two checkpoints are compared by.
    pub fn learned_state(&self) -> Mcaa {
        let mut run = self.clone();
        run.elapsed = 0.0;
        for m in &mut run.history {
            m.zero_wall_clock();
        }
        run
    }

    /// The 0-based stage of the coming ecological step: stages switch every `stage_length`
    /// steps and the last one holds.
    pub fn stage_index(&self) -> usize {
        if !self.scenario.is_staged() {
            return 0;
        }
        (self.iteration / self.scenario.stage_length as usize).min(self.scenario.stages.len() - 1)
    }

    pub fn mu(&self) -> Vec<f64> {
        self.balance.mu()
    }

    /// One ecological step: QD on every island, G mainland generations, the mu update, and the
    /// policies of the best teams back to the islands.
    pub fn step(&mut self, progress: impl FnMut(Phase)) -> Result<Metrics, TrainError> {
        let threads = crate::work::Threads(self.threads.max(1));
        self.step_on(&threads, progress)
    }

    /// [`Mcaa::step`], the islands' candidates and the mainland's team evaluations run by
    /// `exec` ([`crate::work`]); the rest on this process's threads. The result is the same
    /// for any executor.
    pub fn step_on(
        &mut self,
        exec: &dyn Executor,
        mut progress: impl FnMut(Phase),
    ) -> Result<Metrics, TrainError> {
        let start = Instant::now();
        let stage = self.stage_index();
        let scenario = self.scenario.stage(stage)?;
        let threads = self.threads.max(1);
        let partners = self.island_partners();
        let partners = partners.as_ref();
        let mut islands = self.islands_phase(&scenario, partners, exec, &mut progress)?;
        let island_seconds = start.elapsed().as_secs_f64();

        progress(Phase::Mainland);
        let t = Instant::now();
        if self.stage_changed(stage) {
            self.forget_kept_scores();
        }
        // The respond candidates' teams join the kept elites, unscored: ranked on their own
        // episodes as a child is, and, not drawn from mu, not in mu's gradient.
        self.kept.append(&mut islands.responses);
        let mut out = self.mainland_phase(&scenario, exec)?;
        self.rebalance(&out);
        let mainland_seconds = t.elapsed().as_secs_f64();

        progress(Phase::Refine);
        let t = Instant::now();
        let refined = std::mem::take(&mut out.refined);
        let pca_seconds = self.refine_phase(&scenario, refined, partners, threads);
        let refine_seconds = t.elapsed().as_secs_f64();

        let candidates = std::mem::take(&mut out.candidates);
        let validation = self.validation_phase(&scenario, stage, candidates, exec)?;
        self.choose_export();
        self.iteration += 1;
        let step_seconds = start.elapsed().as_secs_f64();
        self.elapsed += step_seconds;
        let seconds = StepSeconds {
            island: island_seconds,
            mainland: mainland_seconds,
            refine: refine_seconds,
            pca: pca_seconds,
            step: step_seconds,
        };
        let m = self.metrics(stage, &islands, &out, validation, seconds);
        self.history.push(m.clone());
        Ok(m)
    }

    /// The last step's best team, to partner the islands' other species, if they take partners.
    fn island_partners(&self) -> Option<Partners> {
        self.partners
            .as_ref()
            .filter(|_| self.cfg.islands.partners)
            .map(|t| Partners {
                policies: t.policies.clone(),
                slots: t.slots.clone(),
                respond: None,
            })
    }

    /// Every island's candidates of this step, trained together on the threads, then told back
    /// to their islands; the archives as QD left them.
    fn islands_phase(
        &mut self,
        scenario: &Scenario,
        partners: Option<&Partners>,
        exec: &dyn Executor,
        progress: &mut impl FnMut(Phase),
    ) -> Result<IslandSummary, TrainError> {
        let mut owner = Vec::new();
        let mut items = Vec::new();
        let mut responding = Vec::new();
        for (i, island) in self.islands.iter_mut().enumerate() {
            progress(Phase::Island(island.species));
            let s = island.species;
            // Respond candidates take the partners' slots of their species in turn, step
            // after step.
            let slots = partners
                .filter(|_| self.cfg.islands.respond.contains(&s))
                .map_or(0, |p| p.slots[s].len());
            for (j, mut c) in island.ask(&self.cfg).into_iter().enumerate() {
                if slots > 0 {
                    c.respond = Some((self.iteration * self.cfg.islands.qd_iterations + j) % slots);
                }
                owner.push(i);
                responding.push(c.respond);
                items.push(WorkItem::Candidate(Box::new(c)));
            }
        }
        let mut ctx = WorkContext::new(scenario, &self.cfg);
        ctx.partners = partners.cloned();
        let trained = exec.run(&ctx, items)?;
        let mut per_island: Vec<Vec<_>> = (0..self.islands.len()).map(|_| Vec::new()).collect();
        let mut responses = Vec::new();
        for ((i, t), respond) in owner.into_iter().zip(trained).zip(responding) {
            match t {
                WorkResult::Trained(t) => {
                    if let (Some(k), Some(p)) = (respond, partners) {
                        let s = self.islands[i].species;
                        responses.push(responded_team(p, s, k, &t.entry.policy));
                    }
                    per_island[i].push(*t)
                }
                WorkResult::Failed(e) => return Err(WorkError::Item(e).into()),
                WorkResult::Teams(_) => {
                    return Err(
                        WorkError::Executor("a candidate came back as team scores".into()).into(),
                    );
                }
            }
        }
        let mut reports: Vec<QdReport> = Vec::new();
        for (island, t) in self.islands.iter_mut().zip(per_island) {
            reports.push(island.tell(t, &self.cfg));
        }
        // The archives as QD left them: refinement replaces them by the mainland's P policies.
        let lambda = self.cfg.islands.lambda;
        let archive: Vec<(usize, usize)> = self
            .islands
            .iter()
            .map(|i| (i.archive.len(), i.archive.coverage(lambda)))
            .collect();
        let reward: Vec<f64> = self
            .islands
            .iter()
            .map(|i| {
                i.archive
                    .entries
                    .iter()
                    .map(|e| e.reward)
                    .fold(0.0, f64::max)
            })
            .collect();
        Ok(IslandSummary {
            archive,
            reward,
            responses,
        })
    }

    /// Whether `stage` (0-based) is not the stage of the last step: a new problem.
    fn stage_changed(&self, stage: usize) -> bool {
        self.history.last().is_some_and(|m| m.stage != stage + 1)
    }

    /// A new stage is a new problem: the kept elites keep their policies (they may still be
    /// good starts) but none of the old stage's episodes, whose scores measured other rules. A
    /// stage-1 elite holding 30 episodes of about 50 outranked stage-2 teams of about 15 for
    /// half a stage, and refinement then reset every island to its policies.
    fn forget_kept_scores(&mut self) {
        for k in &mut self.kept {
            k.score = Default::default();
        }
    }

    /// G mainland generations on the islands' populations (and migrants), from the kept elites;
    /// the elites to keep replace the old.
    fn mainland_phase(
        &mut self,
        scenario: &Scenario,
        exec: &dyn Executor,
    ) -> Result<MainlandOutcome, TrainError> {
        let populations = PerSpecies::from_fn(|s| {
            self.islands[s.index()]
                .population()
                .into_iter()
                .cloned()
                .collect::<Vec<Policy>>()
        });
        let migrants = PerSpecies::from_fn(|s| {
            self.islands[s.index()]
                .migrants()
                .into_iter()
                .cloned()
                .collect::<Vec<Policy>>()
        });
        let mu = self.mu();
        let mut out = evolve_on(
            scenario,
            &populations,
            &migrants,
            std::mem::take(&mut self.kept),
            &mu,
            &self.cfg,
            &mut self.noise,
            &mut self.mainland_seed,
            exec,
        )?;
        self.kept = std::mem::take(&mut out.kept);
        Ok(out)
    }

    /// The mu update (eq. 3) by the configured rule, from the mainland's species fitness.
    fn rebalance(&mut self, out: &MainlandOutcome) {
        let b = &self.cfg.balance;
        match (self.cfg.mainland.composition, b.rule, b.species_fitness) {
            // A fixed composition is never rebalanced.
            (Composition::Fixed, _, _) => {}
            (Composition::Sampled, BalanceRule::Softmax, _) => {
                self.balance.reallocate(&out.species_fitness, b.temperature);
            }
            (_, _, SpeciesFitness::Credit | SpeciesFitness::Member) => {
                self.balance.update(&out.species_fitness, b.alpha, b.nu);
            }
            (_, _, SpeciesFitness::Team) => {
                self.balance.update_standardised(
                    &out.species_fitness,
                    out.balance_mean,
                    out.balance_sd,
                    b.alpha,
                    b.nu,
                );
            }
        }
    }

    /// Behaviour refinement: the best teams' policies back to their islands; the seconds spent
    /// fitting PCAs.
    fn refine_phase(
        &mut self,
        scenario: &Scenario,
        mut refined: PerSpecies<Vec<Policy>>,
        partners: Option<&Partners>,
        threads: usize,
    ) -> f64 {
        let mut pca_seconds = 0.0;
        for island in &mut self.islands {
            let back = std::mem::take(&mut refined[island.species]);
            if !back.is_empty() {
                pca_seconds +=
                    island.replace_population(scenario, back, &self.cfg, partners, threads);
            }
        }
        pca_seconds
    }

    /// The mainland's candidates scored on the held-out validation episodes: the best partners
    /// the islands next step, and those among the stage's [`LEADERS`] best are scored on the
    /// export episodes. The best candidate's validation fitness and POIs visited.
    fn validation_phase(
        &mut self,
        scenario: &Scenario,
        stage: usize,
        candidates: Vec<TeamSnapshot>,
        exec: &dyn Executor,
    ) -> Result<(f64, f64), WorkError> {
        // A new stage is a new problem: the exported team is the best of the current stage.
        if self.stage_changed(stage) {
            self.leaders.clear();
            self.best = None;
        }
        let (cfg, m) = (&self.cfg, &self.cfg.mainland);
        let mut validated: Vec<(TeamSnapshot, (f64, f64))> = Vec::new();
        for team in candidates {
            let v =
                team.evaluate_on(scenario, cfg, m.validation_episodes, VALIDATION_SEED, exec)?;
            validated.push((team, v));
        }
        let best = validated[0].1;
        self.partners = Some(validated[0].0.clone());
        for (team, (v, _)) in validated {
            if !leaders::wants(&self.leaders, v) {
                continue;
            }
            // Trained as it is; deployed, and so scored for export, landed if asked.
            let team = if m.export_land {
                team.landed(scenario)
            } else {
                team
            };
            let (export, export_visited) =
                team.evaluate_on(scenario, cfg, m.export_episodes, EXPORT_SEED, exec)?;
            let team = BestTeam {
                team,
                validation: v,
                export,
                export_visited,
            };
            let (nv, ne) = (m.validation_episodes, m.export_episodes);
            leaders::admit(&mut self.leaders, team, m.leaders, nv, ne);
        }
        Ok(best)
    }

    /// The team to export (`leaders::export_of`).
    fn choose_export(&mut self) {
        self.best = leaders::export_of(&self.leaders, self.cfg.mainland.leaders).cloned();
    }

    /// The step's row of metrics, after the step (iteration, elapsed time and mu updated).
    fn metrics(
        &self,
        stage: usize,
        islands: &IslandSummary,
        out: &MainlandOutcome,
        (validation_fitness, validation_visited): (f64, f64),
        seconds: StepSeconds,
    ) -> Metrics {
        let (export_fitness, export_visited) = self
            .best
            .as_ref()
            .map_or((0.0, 0.0), |b| (b.export, b.export_visited));
        let mu = self.mu();
        let (archive, island_reward) = (&islands.archive, &islands.reward);
        Metrics {
            iteration: self.iteration,
            stage: stage + 1,
            best_team_fitness: out.best_fitness,
            mean_team_fitness: out.mean_fitness,
            pois_visited: out.best_visited,
            validation_fitness,
            validation_visited,
            export_fitness,
            export_visited,
            mu_rover: mu[0],
            mu_drone: mu[1],
            mu_comms: mu[2],
            archive_rover: archive[0].0,
            archive_drone: archive[1].0,
            archive_comms: archive[2].0,
            coverage_rover: archive[0].1,
            coverage_drone: archive[1].1,
            island_reward_rover: island_reward[0],
            island_reward_drone: island_reward[1],
            island_reward_comms: island_reward[2],
            species_fitness_rover: out.species_fitness[0],
            species_fitness_drone: out.species_fitness[1],
            species_fitness_comms: out.species_fitness[2],
            first_generation_best: out.generation_best[0],
            last_generation_best: *out.generation_best.last().unwrap(),
            island_seconds: seconds.island,
            mainland_seconds: seconds.mainland,
            refine_seconds: seconds.refine,
            pca_seconds: seconds.pca,
            step_seconds: seconds.step,
            seconds: self.elapsed,
        }
    }

    /// The best team found so far, frozen.
    pub fn best_bundle(&self) -> Result<Option<TeamBundle>, TrainError> {
        let Some(b) = &self.best else { return Ok(None) };
        Ok(Some(TeamBundle::new(
            &self.scenario.name,
            &self.run_id,
            b.team.policies.clone(),
            b.team.slots.clone(),
        )?))
    }

    /// Writes the whole state atomically: a temporary file, flushed and synced, then renamed over
    /// the old, so that a crash at any point leaves the last complete checkpoint (or none).
    ///
    /// The bytes are read back before anything is written, and must serialise again to
    /// themselves: the state resumes bit for bit (serde_json's `float_roundtrip` parses every
    /// f32 and f64 back to its own bits). A state that would not load as itself is refused here,
    /// the last good checkpoint left in place, rather than found out at `--resume`: chiefly a
    /// NaN or infinite float, for which JSON has no number (serde_json writes `null`, which no
    /// float field reads back).
    ///
    /// Test hook: [`FAULT_CHECKPOINT`] simulates a crash inside this write.
    pub fn save_checkpoint(&self, path: &Path) -> Result<(), TrainError> {
        use std::io::Write;
        let path_buf = || path.to_path_buf();
        let io = |source| TrainError::CheckpointIo {
            path: path_buf(),
            source,
        };
        let fault = CheckpointFault::from_env().map_err(|value| TrainError::FaultHook {
            path: path_buf(),
            value,
        })?;
        let encode = |source| TrainError::CheckpointEncode {
            path: path_buf(),
            source,
        };
        let bytes = serde_json::to_vec(self).map_err(encode)?;
        let back: Mcaa =
            serde_json::from_slice(&bytes).map_err(|source| TrainError::CheckpointNotFinite {
                path: path_buf(),
                source,
            })?;
        if serde_json::to_vec(&back).map_err(encode)? != bytes {
            return Err(TrainError::CheckpointNotItself { path: path_buf() });
        }
        let tmp = path.with_extension("json.tmp");
        {
            let mut f = std::fs::File::create(&tmp).map_err(io)?;
            if fault == Some(CheckpointFault::Partial) {
                let _ = f.write_all(&bytes[..bytes.len() / 2]);
                let _ = f.sync_all();
                std::process::abort();
            }
            f.write_all(&bytes).map_err(io)?;
            f.sync_all().map_err(io)?;
        }
        if fault == Some(CheckpointFault::BeforeRename) {
            std::process::abort();
        }
        std::fs::rename(&tmp, path).map_err(io)?;
        if fault == Some(CheckpointFault::AfterRename) {
            std::process::abort();
        }
        Ok(())
    }

    pub fn load_checkpoint(path: &Path) -> Result<Mcaa, TrainError> {
        let f = std::fs::File::open(path).map_err(|source| TrainError::CheckpointIo {
            path: path.to_path_buf(),
            source,
        })?;
        let mut run: Mcaa =
            serde_json::from_reader(std::io::BufReader::new(f)).map_err(|source| {
                TrainError::CheckpointUnreadable {
                    path: path.to_path_buf(),
                    source,
                }
            })?;
        if run.format_version == 2 {
            run.cfg.mainland.ranking = crate::config::Ranking::Mean;
            run.format_version = CHECKPOINT_VERSION;
        }
        if run.format_version != CHECKPOINT_VERSION {
            return Err(TrainError::CheckpointVersion {
                path: path.to_path_buf(),
                found: run.format_version,
            });
        }
        Ok(run)
    }
}

/// The partners' team with slot `k` of species `s` taken by `policy`, as an unscored kept team
/// (slots in team order).
fn responded_team(partners: &Partners, s: Species, k: usize, policy: &Policy) -> KeptTeam {
    let mut members = Vec::new();
    for x in Species::ALL {
        for (j, &q) in partners.slots[x].iter().enumerate() {
            let p = if x == s && j == k {
                policy.clone()
            } else {
                partners.policies[q].clone()
            };
            members.push((x, p));
        }
    }
    KeptTeam {
        members,
        score: Default::default(),
    }
}

#[cfg(test)]
mod respond_tests {
    use super::*;

    /// The responded team is the partners' team, slot by slot in team order, with the one
    /// slot of the responding species taken by the candidate, unscored.
    #[test]
    fn a_responded_team_is_the_partners_with_one_slot_taken() {
        let scenario = Scenario::load("loose").unwrap();
        let mut noise = Noise::new(3);
        let mut policy = |s| {
            Policy::new(
                policies::PolicySpec::for_scenario(&scenario, s, &policies::DEFAULT_HIDDEN),
                &mut noise,
            )
        };
        let (r, c0, c1, x) = (
            policy(Species::Rover),
            policy(Species::Comms),
            policy(Species::Comms),
            policy(Species::Comms),
        );
        let partners = Partners {
            policies: vec![r.clone(), c0.clone(), c1.clone()],
            slots: PerSpecies([vec![0, 0], vec![], vec![1, 2, 1]]),
            respond: None,
        };
        let team = responded_team(&partners, Species::Comms, 1, &x);
        let want = vec![
            (Species::Rover, r.clone()),
            (Species::Rover, r),
            (Species::Comms, c0.clone()),
            (Species::Comms, x),
            (Species::Comms, c0),
        ];
        assert!(
            team.members == want,
            "members in team order, slot 1 of comms taken"
        );
        assert_eq!(team.score.episodes, 0, "unscored");
    }
}
