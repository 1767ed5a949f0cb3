//! The training configuration: every hyperparameter of LEARNER.md, with its defaults, in TOML.

use policies::PpoConfig;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    pub islands: IslandConfig,
    pub mainland: MainlandConfig,
    pub balance: BalanceConfig,
    pub ppo: PpoConfig,
}

/// The fast behavioural time scale.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IslandConfig {
    /// Population P of each island, and the size of what refinement sends back.
    pub population: usize,
    /// QD iterations J per ecological step (comms: J x K PPO updates instead).
    pub qd_iterations: usize,
    /// PPO updates K of each QD iteration's retraining.
    pub ppo_updates: usize,
    /// Archive insertion: a policy farther than lambda from its nearest neighbour is added.
    pub lambda: f32,
    /// PCA components of the behaviour space.
    pub pca_components: usize,
    /// Gaussian mutation (ref: MERL).
    pub mutation_prob: f32,
    pub mutation_sigma: f32,
    /// Episodes R over which a policy's agent reward and trajectory are measured.
    pub eval_episodes: usize,
    /// The archive keeps at most this many policies (the lowest agent reward goes first).
    pub max_archive: usize,
}

/// The slow ecological time scale.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MainlandConfig {
    /// |T| teams per ecological step.
    pub teams: usize,
    /// N agents per team.
    pub team_size: usize,
    /// G generations per ecological step.
    pub generations: usize,
    /// Fraction e of the teams kept as elites.
    pub elite_fraction: f32,
    pub tournament: usize,
    /// Episodes R (seeds) over which a team's fitness is averaged.
    pub eval_episodes: usize,
    /// Held-out episodes (fixed seeds, never trained on) on which each step's best team is
    /// re-scored; the exported team is the best by this score. Not in the paper: the mainland's
    /// own best is the maximum of |T| noisy R-episode scores, which overstates it.
    pub validation_episodes: usize,
}

/// Team balancing, eq. 3.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BalanceConfig {
    pub alpha: f64,
    /// Entropy weight nu (ref).
    pub nu: f64,
}

impl Default for IslandConfig {
    fn default() -> Self {
        IslandConfig {
            population: 16,
            qd_iterations: 4,
            ppo_updates: 3,
            lambda: 0.1,
            pca_components: 4,
            mutation_prob: 0.1,
            mutation_sigma: 0.1,
            eval_episodes: 2,
            max_archive: 64,
        }
    }
}

impl Default for MainlandConfig {
    fn default() -> Self {
        MainlandConfig {
            teams: 32,
            team_size: 20,
            generations: 10,
            elite_fraction: 0.2,
            tournament: 3,
            eval_episodes: 3,
            validation_episodes: 16,
        }
    }
}

impl Default for BalanceConfig {
    fn default() -> Self {
        BalanceConfig {
            alpha: 0.05,
            nu: 0.01,
        }
    }
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            islands: IslandConfig::default(),
            mainland: MainlandConfig::default(),
            balance: BalanceConfig::default(),
            ppo: PpoConfig {
                envs: 4,
                ..PpoConfig::default()
            },
        }
    }
}

/// Why a config was refused: the field (`islands.lambda`) and the reason.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("training config `{source_name}`: field `{field}`: {reason}")]
pub struct ConfigError {
    pub source_name: String,
    pub field: String,
    pub reason: String,
}

impl TrainConfig {
    pub fn from_toml(text: &str, source_name: &str) -> Result<TrainConfig, ConfigError> {
        let cfg: TrainConfig = toml::from_str(text).map_err(|e| ConfigError {
            source_name: source_name.into(),
            field: e
                .span()
                .map(|s| env_sim::scenario::toml_field_at(text, s.start))
                .unwrap_or_else(|| "(file)".into()),
            reason: e.message().trim().to_string(),
        })?;
        cfg.validate().map_err(|(field, reason)| ConfigError {
            source_name: source_name.into(),
            field,
            reason,
        })?;
        Ok(cfg)
    }

    pub fn load(path: &std::path::Path) -> Result<TrainConfig, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError {
            source_name: path.display().to_string(),
            field: "(file)".into(),
            reason: format!("cannot read: {e}"),
        })?;
        TrainConfig::from_toml(&text, &path.display().to_string())
    }

    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a config always serialises")
    }

    pub fn validate(&self) -> Result<(), (String, String)> {
        let at_least = |f: &str, v: usize, min: usize| {
            if v >= min {
                Ok(())
            } else {
                Err((f.to_string(), format!("{v} must be at least {min}")))
            }
        };
        let i = &self.islands;
        at_least("islands.population", i.population, 1)?;
        at_least("islands.ppo_updates", i.ppo_updates, 1)?;
        at_least("islands.pca_components", i.pca_components, 1)?;
        at_least("islands.eval_episodes", i.eval_episodes, 1)?;
        at_least("islands.max_archive", i.max_archive, i.population)?;
        if !(i.lambda.is_finite() && i.lambda >= 0.0) {
            return Err((
                "islands.lambda".into(),
                format!("{} must be a non-negative number", i.lambda),
            ));
        }
        if !(0.0..=1.0).contains(&i.mutation_prob) {
            return Err((
                "islands.mutation_prob".into(),
                format!("{} is not in [0, 1]", i.mutation_prob),
            ));
        }
        if !(i.mutation_sigma.is_finite() && i.mutation_sigma >= 0.0) {
            return Err((
                "islands.mutation_sigma".into(),
                format!("{} must be non-negative", i.mutation_sigma),
            ));
        }
        let m = &self.mainland;
        at_least("mainland.teams", m.teams, 2)?;
        at_least("mainland.team_size", m.team_size, 1)?;
        at_least("mainland.generations", m.generations, 1)?;
        at_least("mainland.tournament", m.tournament, 1)?;
        at_least("mainland.eval_episodes", m.eval_episodes, 1)?;
        at_least("mainland.validation_episodes", m.validation_episodes, 1)?;
        if !(m.elite_fraction > 0.0 && m.elite_fraction < 1.0) {
            return Err((
                "mainland.elite_fraction".into(),
                format!("{} is not in (0, 1)", m.elite_fraction),
            ));
        }
        let b = &self.balance;
        if !(b.alpha.is_finite() && b.alpha >= 0.0) {
            return Err((
                "balance.alpha".into(),
                format!("{} must be non-negative", b.alpha),
            ));
        }
        if !(b.nu.is_finite() && b.nu >= 0.0) {
            return Err((
                "balance.nu".into(),
                format!("{} must be non-negative", b.nu),
            ));
        }
        self.ppo
            .validate()
            .map_err(|(f, r)| (format!("ppo.{f}"), r))
    }
}
