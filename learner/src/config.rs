//! The training configuration: every hyperparameter of docs/LEARNER.md, with its defaults, in TOML.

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
    /// K for comms candidates when comms search by QD. PPO on a station's dense reward learns
    /// within about 20 updates to settle on its first step, wherever it stands (settling
    /// triples the radius at once; moving out first pays only later), and K updates per
    /// candidate pull every comms policy there; at 0 the comms population varies by mutation
    /// alone, as in MAP-Elites, and keeps stations that move before they settle.
    pub comms_ppo_updates: usize,
    /// Archive insertion: a policy farther than lambda from its nearest neighbour is added.
    pub lambda: f32,
    /// PCA components of the behaviour space.
    pub pca_components: usize,
    /// Gaussian mutation (ref: MERL).
    pub mutation_prob: f32,
    pub mutation_sigma: f32,
    /// What a mutation perturbs (islands, mainland and refinement alike): `all`, every weight,
    /// bias and log-std by sigma (MERL's operator, the default); `hidden`, the hidden layers
    /// only, the action head and the log-std left to PPO; `relative`, every layer by sigma
    /// times its weights' root mean square. Under `all` the noise adds up along a lineage
    /// until every layer's weights have a root mean square near 0.4 (a new head's is 0.003,
    /// PPO alone keeps it near 0.05), the pre-squash outputs reach several units and the moves
    /// sit at the squash's bound. Not in the paper, whose mutation is unspecified.
    #[serde(default)]
    pub mutation_scope: policies::operators::MutationScope,
    /// Each mutation first shrinks every weight and bias in its scope by 1 - decay (0, the
    /// default, never): the noise then no longer adds up without bound, a weight's mean
    /// square settling at prob sigma^2 / (2 decay) (0.0125: a root mean square of 0.2).
    /// Not in the paper.
    #[serde(default)]
    pub mutation_decay: f32,
    /// Episodes R over which a policy's agent reward and trajectory are measured.
    pub eval_episodes: usize,
    /// The archive keeps at most this many policies (the lowest agent reward goes first).
    pub max_archive: usize,
    /// Comms islands search like the others (a population of P policies, QD on the descriptor
    /// (v, closest station, closest POI, settled)), so that a team can hold stations that go to
    /// different places. `false` is the paper's single comms policy trained by PPO alone.
    pub comms_qd: bool,
    /// What a comms policy's trajectory descriptor records when comms search by QD: `motion`
    /// (v, closest station, closest POI, settled) or `place` (x / W, y / H, closest station,
    /// settled: where the stations go and when they settle, so that the archive keeps stations
    /// that cover different parts of the world and the mainland can assemble a spread team).
    pub comms_descriptor: CommsDescriptor,
    /// Initial pre-squash mean of a new comms policy's settle output. At 0 (the paper's
    /// networks) settle starts at the 0.5 threshold and stations settle within their first
    /// steps; at -0.75 a station starts moving (deterministic settle 0.18) while PPO's sampled
    /// settle (std 0.6 before the squash) crosses the threshold on about one step in ten, so
    /// training still sees stations settle at many times and places. Measured on loose (40
    /// ecological steps, held-out fitness on 100 unseen seeds): -0.75 119, 0 108, -1.5 89.
    pub settle_bias: f32,
    /// New rover and drone policies start at the radius or height that lasts the episode at
    /// full speed (`Species::sustainable_setting`: loose rovers 3.3, drones 2.0) instead of the
    /// middle of the range (the paper's networks: rovers 6.5, which runs a rover dry by step 34).
    pub sustainable_start: bool,
    /// PPO's mean penalty (`ppo.mean_penalty`) pulls each pre-squash mean toward where a new
    /// policy of the island starts (a rover's sustainable radius, a station's settle bias, a
    /// move of 0) rather than toward 0, the middle of each range: with the penalty drawing to
    /// the middle, a rover's radius drifts to 6.5 where the advantages do not hold it down, and
    /// a station's settle to the 0.5 threshold. No effect without the penalty.
    pub anchor_means: bool,
    /// Islands train beside partners: the other species of the mainland's last best team,
    /// frozen, so that rovers learn to capture where that team's stations cover and stations
    /// to cover where its rovers capture (cooperative coevolution's "best collaborator"). The
    /// paper's islands (`false`) hold one species alone.
    pub partners: bool,
    /// Which episodes an island scores its policies on (their agent reward and descriptor):
    /// `fresh` ones for every evaluation, or the same `eval_episodes` ones for every evaluation
    /// of the run (`common`), so that the archive compares policies on common seeds, as the
    /// mainland's paired ranking does its teams; PPO still trains on episodes of its own.
    pub eval_seeds: EvalSeeds,
    /// How an island searches: `qd` (algorithm 1: J mutated candidates, each retrained with K
    /// PPO updates, kept by novelty in the behaviour space) or `learner` (the baselines: one PPO
    /// learner per species, J x K updates an ecological step, carried from step to step, whose
    /// policy then replaces the population's member of lowest agent reward, as MERL's policy
    /// gradient learner migrates into its evolutionary population).
    pub search: Search,
    /// The species whose candidates train as one member of the mainland's last best team (its
    /// partners, `partners` on): each candidate plays one slot of its species there, slot by
    /// slot in turn, beside that team's own policies in every other slot, its own species'
    /// included, and is scored there; then the mainland also tries that team with the slot
    /// taken by the candidate. A species whose members must differ (stations must cover
    /// different places) otherwise trains as if every member of the team were the policy
    /// being trained. Empty (the default) is each island's own world. Not in the paper.
    #[serde(default)]
    pub respond: Vec<env_sim::Species>,
    /// What an island's first policies are: `fresh` networks (the paper), or `greedy`, each a
    /// clone of the `greedy` script's play of its species (behaviour cloning: the script's
    /// actions on what the policy reads in its place, over the scenario's team and teams of
    /// other sizes), the population its mutated copies. Beyond the paper, off by default and
    /// in `configs/paper.toml`; `mcaa experiment`'s method `mcaa-greedy-start`.
    #[serde(default)]
    pub start: IslandStart,
}

/// What an island starts from (`islands.start`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum IslandStart {
    #[default]
    Fresh,
    Greedy,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EvalSeeds {
    Fresh,
    Common,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CommsDescriptor {
    Motion,
    Place,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Search {
    Qd,
    Learner,
}

/// How the mainland makes up its teams.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Composition {
    /// Each slot's species drawn from mu (algorithm 2).
    Sampled,
    /// Every team holds round(mu N) of each species (largest remainders), and mu never moves:
    /// the fixed compositions of the MERL and ICM baselines.
    Fixed,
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
    /// How the mainland makes a child team: `swap` (docs/LEARNER.md: a whole policy of an elite team
    /// replaces one of the same species in the selected team) or `neuron` (the first version:
    /// a neuron-wise mix of the two policies' weights).
    pub crossover: Crossover,
    /// Elite teams survive from one ecological step to the next with the episodes they have
    /// been scored on, and are ranked on the mean over all of them. `false` is the paper's
    /// mainland, which samples every team afresh each ecological step.
    pub keep_elites: bool,
    /// Probability that a child's mutated slot takes a random policy of its species from the
    /// island instead of Gaussian noise: how the islands' latest PPO-trained policies reach the
    /// teams the mainland has already assembled. 0 is the paper's mainland, where island
    /// policies enter only through the teams sampled at the start of an ecological step.
    pub island_migration: f32,
    /// Teams of each step (the last generation's best first) re-scored on the validation
    /// episodes as candidates for export.
    pub export_candidates: usize,
    /// Fresh episodes (seeds used for nothing else) on which a validated candidate that enters
    /// the run's best few is scored again; the exported team is the best by this score, so its
    /// figure is not the maximum of the very scores it was chosen on.
    pub export_episodes: usize,
    pub composition: Composition,
    /// What teams are ranked by: `mean` (their mean fitness over every episode they have
    /// played) or `paired` (the same, less each generation's seed difficulty: how much better
    /// than before the teams already scored did on that generation's common seeds). Under
    /// `mean` a child scored on 3 easy seeds outranks an elite scored on 30; under `paired` every
    /// comparison is one on common seeds, as the children's among themselves already are.
    pub ranking: Ranking,
    /// How refinement fills each island's population beyond the elite teams' policies:
    /// `crossover` (the paper's: neuron-wise crossovers of two policies of the other teams) or
    /// `mutated-elites` (mutated copies of the elite policies, in turn, with the islands'
    /// mutation). A species with about 3 members a team has few elite policies, so under
    /// `crossover` most of its archive is crossovers of non-elite policies, sampled as often as
    /// the elites' when teams are drawn: an estimate of that species' worth biased down.
    pub refine_fill: RefineFill,
    /// Probability that a child team moves one slot to another species (a policy of that
    /// species from the elite team, else one from its island): the team size stays, its
    /// composition changes. 0 is the paper's mainland, where a team keeps the composition it
    /// was drawn with and only mu moves compositions.
    pub species_move: f32,
    /// How the run's few best teams, the candidates for export, are kept: `validation` (the
    /// default) keeps the best few by the validation score alone and exports the best of them
    /// on the export episodes; `pooled` ranks each on the mean over every held-out episode it
    /// has played, validation and export together, and exports the first. Under `validation`,
    /// hundreds of steps of teams compete on 16 episodes, so the few kept are the luckiest,
    /// and a team that scored well on the export episodes is dropped as soon as luckier ones
    /// come (the exported team's export score fell late in most runs); measured, `pooled`
    /// keeps those teams and exports no better on unseen seeds (docs/RESULTS.md). Training is
    /// the same under either. Not in the paper.
    pub leaders: Leaders,
    /// The exported team's rovers land (`policies::MemoryFeature::Land`): a move of theirs
    /// that would pass a POI their two readings locate ends on it. Training is unchanged step
    /// for step (the islands, the generations, the validation that picks the partners and the
    /// candidates): the candidates are scored on the export episodes as they will be deployed,
    /// landed, and the bundle's rover policies read `land`, so `simulate`, `launch` and the
    /// agent nodes play it. Trained with `land` (in `ppo.memory`) the rovers learned slower and
    /// ended lower; the networks that learned without it head for their POIs and pass them,
    /// which landing turns into the whole value (docs/RESULTS.md). Not in the paper.
    pub export_land: bool,
}

/// How the candidates for export are kept ([`MainlandConfig::leaders`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Leaders {
    /// The best few by validation; the export the best of them on the export episodes.
    #[default]
    Validation,
    /// The best few by the mean over validation and export episodes together, which the
    /// export is too.
    Pooled,
}

/// How refinement fills the islands' populations ([`MainlandConfig::refine_fill`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RefineFill {
    #[default]
    Crossover,
    MutatedElites,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Ranking {
    Mean,
    Paired,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Crossover {
    Swap,
    Neuron,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SpeciesFitness {
    /// Eq. 1-2 as written: the species' summed credit, averaged over the teams.
    Credit,
    /// The team fitness averaged over the members of the species (sum over teams of n_i phi
    /// over sum of n_i): with slots drawn from mu, J^T f is the exact gradient of the expected
    /// team fitness, so a species rises when teams with more of it score more.
    Team,
    /// The species' mean return per member: its credit summed over the last generation's teams
    /// over its members in them (Malthusian RL's fitness of a species).
    Member,
}

/// How mu follows the species' fitness.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BalanceRule {
    /// Eq. 3: a policy-gradient step on w.
    Gradient,
    /// mu re-allocated each ecological step as a softmax of the species' fitness (divided by
    /// its largest magnitude and by `temperature`): Malthusian RL's population dynamics.
    Softmax,
}

/// Team balancing, eq. 3.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BalanceConfig {
    pub alpha: f64,
    /// Entropy weight nu (ref).
    pub nu: f64,
    pub species_fitness: SpeciesFitness,
    pub rule: BalanceRule,
    /// Temperature of the `softmax` rule.
    pub temperature: f64,
    /// mu at the start (rover, drone, comms; normalised); uniform when absent. With
    /// `mainland.composition = "fixed"` the composition of every team.
    pub initial_mu: Option<[f64; 3]>,
}

impl Default for IslandConfig {
    fn default() -> Self {
        IslandConfig {
            population: 16,
            qd_iterations: 4,
            ppo_updates: 3,
            comms_ppo_updates: 3,
            lambda: 0.1,
            pca_components: 4,
            mutation_prob: 0.1,
            mutation_sigma: 0.1,
            mutation_scope: policies::operators::MutationScope::All,
            mutation_decay: 0.0,
            eval_episodes: 2,
            max_archive: 64,
            comms_qd: true,
            comms_descriptor: CommsDescriptor::Motion,
            settle_bias: -0.75,
            sustainable_start: true,
            anchor_means: false,
            partners: true,
            eval_seeds: EvalSeeds::Fresh,
            search: Search::Qd,
            respond: Vec::new(),
            start: IslandStart::Fresh,
        }
    }
}

impl IslandConfig {
    /// The mutation the islands, the mainland's children and refinement all apply.
    pub fn mutation(&self) -> policies::operators::Mutation {
        policies::operators::Mutation {
            prob: self.mutation_prob,
            sigma: self.mutation_sigma,
            scope: self.mutation_scope,
            decay: self.mutation_decay,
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
            crossover: Crossover::Swap,
            keep_elites: true,
            island_migration: 0.0,
            export_candidates: 3,
            export_episodes: 64,
            composition: Composition::Sampled,
            ranking: Ranking::Mean,
            refine_fill: RefineFill::Crossover,
            species_move: 0.0,
            leaders: Leaders::Validation,
            // The exported rovers land what they pass (docs/RESULTS.md).
            export_land: true,
        }
    }
}

impl Default for BalanceConfig {
    fn default() -> Self {
        BalanceConfig {
            alpha: 0.05,
            nu: 0.01,
            species_fitness: SpeciesFitness::Team,
            rule: BalanceRule::Gradient,
            temperature: 1.0,
            initial_mu: None,
        }
    }
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            islands: IslandConfig::default(),
            mainland: MainlandConfig::default(),
            balance: BalanceConfig::default(),
            ppo: PpoConfig::default(),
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
    /// The paper's algorithm as docs/LEARNER.md states it, every option beyond it turned off: one
    /// comms policy starting at the settle threshold, features `log1p` on everything, unscaled
    /// PPO rewards, teams drawn afresh each ecological step, species fitness by credit.
    pub fn paper() -> TrainConfig {
        TrainConfig::default().with_paper_options()
    }

    /// This config's sizes and budgets with every option beyond the paper set to the paper's
    /// value: how an experiment runs the paper's variant at the scale of its other methods.
    pub fn with_paper_options(self) -> TrainConfig {
        let mut cfg = self;
        cfg.islands.comms_qd = false;
        cfg.islands.settle_bias = 0.0;
        cfg.islands.partners = false;
        cfg.islands.respond.clear();
        cfg.islands.sustainable_start = false;
        cfg.islands.anchor_means = false;
        cfg.islands.start = IslandStart::Fresh;
        cfg.islands.mutation_scope = policies::operators::MutationScope::All;
        cfg.islands.mutation_decay = 0.0;
        cfg.mainland.keep_elites = false;
        cfg.mainland.ranking = Ranking::Mean;
        cfg.mainland.island_migration = 0.0;
        cfg.mainland.refine_fill = RefineFill::Crossover;
        cfg.mainland.species_move = 0.0;
        cfg.mainland.export_land = false;
        cfg.balance.species_fitness = SpeciesFitness::Credit;
        cfg.ppo.features = policies::Features::Log1p;
        cfg.ppo.slot_input.clear();
        cfg.ppo.slot_encoding = policies::SlotEncoding::Code;
        cfg.ppo.memory.clear();
        cfg.ppo.scale_rewards = false;
        cfg.ppo.reward = env_sim::RewardKind::Dense;
        cfg.ppo.critic_time = false;
        cfg.ppo.max_log_std = None;
        cfg.ppo.mean_penalty = 0.0;
        cfg.ppo.noise = policies::NoiseSpace::PreSquash;
        cfg.ppo.squash_gradient = policies::SquashGradient::Tanh;
        cfg
    }

    /// MERL (Majumdar et al., 2020) at this config's sizes: per species an evolutionary
    /// population on the team fitness (the mainland, elites kept) and a PPO learner on the dense
    /// reward (eq. 10) that migrates into it (`islands.search = "learner"`), every team of the
    /// fixed composition `balance.initial_mu` (uniform when absent). Its evolution ranks teams
    /// by their mean fitness, as an evolutionary algorithm does, not MCAA's paired ranking.
    pub fn with_merl(self) -> TrainConfig {
        let mut cfg = self;
        cfg.islands.search = Search::Learner;
        cfg.islands.partners = false;
        cfg.ppo.reward = env_sim::RewardKind::Dense;
        cfg.mainland.composition = Composition::Fixed;
        cfg.mainland.keep_elites = true;
        cfg.mainland.ranking = Ranking::Mean;
        cfg.mainland.island_migration = 0.2;
        cfg
    }

    /// Malthusian RL (Leibo et al., 2019) at this config's sizes: PPO learners per species on
    /// the team-derived reward (the credit of eq. 9, as increments), teams drawn from mu and
    /// never evolved (one generation a step), and mu re-allocated each step as a softmax of each
    /// species' mean return per member. (The paper's four islands each hold their own mu; here
    /// one mainland holds one.)
    pub fn with_malthusian(self) -> TrainConfig {
        let mut cfg = self;
        cfg.islands.search = Search::Learner;
        cfg.ppo.reward = env_sim::RewardKind::Increment;
        cfg.mainland.composition = Composition::Sampled;
        cfg.mainland.generations = 1;
        cfg.mainland.keep_elites = false;
        cfg.mainland.island_migration = 0.0;
        cfg.balance.rule = BalanceRule::Softmax;
        cfg.balance.species_fitness = SpeciesFitness::Member;
        cfg.balance.temperature = 0.5;
        cfg
    }

    /// PPO with the intrinsic curiosity module (Pathak et al., 2017) at this config's sizes: one
    /// learner per species on the dense reward plus eta 0.01 of curiosity, every agent of a
    /// species running it (a population of one), teams of the fixed composition, no evolution.
    pub fn with_icm(self) -> TrainConfig {
        let mut cfg = self;
        cfg.islands.search = Search::Learner;
        cfg.islands.partners = false;
        cfg.islands.population = 1;
        cfg.ppo.reward = env_sim::RewardKind::Dense;
        cfg.ppo.curiosity = 0.01;
        cfg.mainland.composition = Composition::Fixed;
        cfg.mainland.generations = 1;
        cfg.mainland.keep_elites = false;
        cfg.mainland.island_migration = 0.0;
        cfg
    }

    pub fn from_toml(text: &str, source_name: &str) -> Result<TrainConfig, ConfigError> {
        let cfg: TrainConfig = toml::from_str(text).map_err(|e| ConfigError {
            source_name: source_name.into(),
            field: e
                .span()
                .map(|s| env_sim::toml_field_at(text, s.start))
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
        if !(0.0..1.0).contains(&i.mutation_decay) {
            return Err((
                "islands.mutation_decay".into(),
                format!("{} is not in [0, 1)", i.mutation_decay),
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
        at_least("mainland.export_candidates", m.export_candidates, 1)?;
        at_least("mainland.export_episodes", m.export_episodes, 1)?;
        for (f, v) in [
            ("mainland.island_migration", m.island_migration),
            ("mainland.species_move", m.species_move),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err((f.into(), format!("{v} is not in [0, 1]")));
            }
        }
        if !i.settle_bias.is_finite() {
            return Err((
                "islands.settle_bias".into(),
                format!("{} must be a finite number", i.settle_bias),
            ));
        }
        if !(m.elite_fraction > 0.0 && m.elite_fraction < 1.0) {
            return Err((
                "mainland.elite_fraction".into(),
                format!("{} is not in (0, 1)", m.elite_fraction),
            ));
        }
        let b = &self.balance;
        if !(b.temperature.is_finite() && b.temperature > 0.0) {
            return Err((
                "balance.temperature".into(),
                format!("{} must be a positive number", b.temperature),
            ));
        }
        if let Some(mu) = b.initial_mu
            && !(mu.iter().all(|x| x.is_finite() && *x >= 0.0) && mu.iter().sum::<f64>() > 0.0)
        {
            return Err((
                "balance.initial_mu".into(),
                format!("{mu:?} must be three non-negative shares, not all 0"),
            ));
        }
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
