//! The whole of MCAA: islands, mainland, team balancing and refinement, one ecological step at a
//! time, with metrics and atomic checkpoints.

use crate::balance::TeamBalance;
use crate::config::TrainConfig;
use crate::island::{Island, QdReport};
use crate::mainland::{TeamSnapshot, evolve};
use env_sim::{PerSpecies, Scenario, Species};
use policies::{Noise, Policy, TeamBundle};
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

#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    #[error(transparent)]
    Scenario(#[from] env_sim::ScenarioError),
    #[error(transparent)]
    Ppo(#[from] policies::ppo::PpoError),
    #[error(transparent)]
    Bundle(#[from] policies::BundleError),
    #[error("checkpoint {0}: {1}")]
    Checkpoint(String, String),
    #[error("invalid training config: field `{0}`: {1}")]
    Config(String, String),
}

/// Seeds of the held-out validation episodes: far from every training seed (islands count from
/// 2^32, the mainland from 2^48, PPO draws its own).
pub const VALIDATION_SEED: u64 = 0xA11D_0000_0000_0000;

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct BestTeam {
    pub team: TeamSnapshot,
    /// Team fitness on the validation episodes.
    pub validation: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Mcaa {
    pub scenario: Scenario,
    pub cfg: TrainConfig,
    pub seed: u64,
    pub iteration: usize,
    pub balance: TeamBalance,
    pub islands: Vec<Island>,
    pub noise: Noise,
    pub mainland_seed: u64,
    /// The best team found so far in the current stage, by its held-out score.
    pub best: Option<BestTeam>,
    pub history: Vec<Metrics>,
    pub elapsed: f64,
    pub run_id: String,
}

impl Mcaa {
    pub fn new(scenario: &Scenario, cfg: TrainConfig, seed: u64) -> Result<Mcaa, TrainError> {
        cfg.validate().map_err(|(f, r)| TrainError::Config(f, r))?;
        let mut noise = Noise::new(seed);
        let stage0 = scenario.stage(0)?;
        let islands = Species::ALL
            .iter()
            .map(|&s| Island::new(&stage0, s, &cfg, noise.fork()))
            .collect();
        Ok(Mcaa {
            scenario: scenario.clone(),
            cfg,
            seed,
            iteration: 0,
            balance: TeamBalance::uniform(3),
            islands,
            noise,
            mainland_seed: 1 << 48,
            best: None,
            history: Vec::new(),
            elapsed: 0.0,
            run_id: format!("mcaa-{}-seed{seed}", scenario.name),
        })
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
    pub fn step(&mut self, mut progress: impl FnMut(Phase)) -> Result<Metrics, TrainError> {
        let start = Instant::now();
        let stage = self.stage_index();
        let scenario = self.scenario.stage(stage)?;
        let mut reports: Vec<QdReport> = Vec::new();
        for island in &mut self.islands {
            progress(Phase::Island(island.species));
            reports.push(island.qd_iterations(&scenario, &self.cfg)?);
        }
        let island_seconds = start.elapsed().as_secs_f64();
        // The archives as QD left them: refinement replaces them by the mainland's P policies.
        let lambda = self.cfg.islands.lambda;
        let archive: Vec<(usize, usize)> = self
            .islands
            .iter()
            .map(|i| (i.archive.len(), i.archive.coverage(lambda)))
            .collect();

        progress(Phase::Mainland);
        let t = Instant::now();
        let populations = PerSpecies::from_fn(|s| {
            self.islands[s.index()]
                .population()
                .into_iter()
                .cloned()
                .collect::<Vec<Policy>>()
        });
        let mu = self.mu();
        let out = evolve(
            &scenario,
            &populations,
            &mu,
            &self.cfg,
            &mut self.noise,
            &mut self.mainland_seed,
        );
        self.balance.update(
            &out.species_fitness,
            self.cfg.balance.alpha,
            self.cfg.balance.nu,
        );
        let mainland_seconds = t.elapsed().as_secs_f64();

        progress(Phase::Refine);
        let t = Instant::now();
        let mut refined = out.refined;
        let mut pca_seconds = 0.0;
        for island in &mut self.islands {
            let back = std::mem::take(&mut refined[island.species]);
            if !back.is_empty() {
                pca_seconds += island.replace_population(&scenario, back, &self.cfg.islands);
            }
        }
        let refine_seconds = t.elapsed().as_secs_f64();

        let (validation_fitness, validation_visited) = out.best_team.evaluate(
            &scenario,
            self.cfg.mainland.validation_episodes,
            VALIDATION_SEED,
        );
        // A new stage is a new problem: the exported team is the best of the current stage.
        let new_stage = self.history.last().is_some_and(|m| m.stage != stage + 1);
        if new_stage
            || self
                .best
                .as_ref()
                .is_none_or(|b| validation_fitness > b.validation)
        {
            self.best = Some(BestTeam {
                team: out.best_team,
                validation: validation_fitness,
            });
        }
        self.iteration += 1;
        self.elapsed += start.elapsed().as_secs_f64();
        let mu = self.mu();
        let m = Metrics {
            iteration: self.iteration,
            stage: stage + 1,
            best_team_fitness: out.best_fitness,
            mean_team_fitness: out.mean_fitness,
            pois_visited: out.best_visited,
            validation_fitness,
            validation_visited,
            mu_rover: mu[0],
            mu_drone: mu[1],
            mu_comms: mu[2],
            archive_rover: archive[0].0,
            archive_drone: archive[1].0,
            archive_comms: archive[2].0,
            coverage_rover: archive[0].1,
            coverage_drone: archive[1].1,
            species_fitness_rover: out.species_fitness[0],
            species_fitness_drone: out.species_fitness[1],
            species_fitness_comms: out.species_fitness[2],
            first_generation_best: out.generation_best[0],
            last_generation_best: *out.generation_best.last().unwrap(),
            island_seconds,
            mainland_seconds,
            refine_seconds,
            pca_seconds,
            seconds: self.elapsed,
        };
        self.history.push(m.clone());
        Ok(m)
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

    /// Writes the whole state atomically: a temporary file, flushed, then renamed over the old.
    pub fn save_checkpoint(&self, path: &Path) -> Result<(), TrainError> {
        let err = |e: String| TrainError::Checkpoint(path.display().to_string(), e);
        let tmp = path.with_extension("json.tmp");
        {
            use std::io::Write;
            let f = std::fs::File::create(&tmp).map_err(|e| err(e.to_string()))?;
            let mut w = std::io::BufWriter::new(f);
            serde_json::to_writer(&mut w, self).map_err(|e| err(e.to_string()))?;
            w.flush().map_err(|e| err(e.to_string()))?;
            w.get_ref().sync_all().map_err(|e| err(e.to_string()))?;
        }
        std::fs::rename(&tmp, path).map_err(|e| err(e.to_string()))
    }

    pub fn load_checkpoint(path: &Path) -> Result<Mcaa, TrainError> {
        let err = |e: String| TrainError::Checkpoint(path.display().to_string(), e);
        let f = std::fs::File::open(path).map_err(|e| err(e.to_string()))?;
        serde_json::from_reader(std::io::BufReader::new(f))
            .map_err(|e| err(format!("unreadable: {e}")))
    }
}
