//! An ecological step's parallel work as pure work items, and the executors that run them.
//!
//! A [`WorkItem`] holds everything its result depends on but what the items of one batch share,
//! which travels once as a [`WorkContext`]: the scenario's stage, the config, the islands'
//! partner team, the pool of policies the teams draw from. Seeds are fixed before an item is
//! made. So an item's result is a pure function of (context, item), and an executor may run the
//! items anywhere, in any order: [`Threads`] (the default, `par_map` over this process's threads)
//! or one that sends them through bytes to other processes or machines ([`OverTheWire`] does
//! that in-process, as a check that nothing is lost on the way). Results come back in item
//! order, so a run is the same bit for bit whatever runs its items.

use crate::config::TrainConfig;
use crate::island::{Candidate, Trained};
use crate::parallel::par_map;
use env_sim::{Scenario, Species};
use policies::{Partners, Policy};
use serde::{Deserialize, Serialize};

/// What a worker and a driver must agree on to exchange work: the crate's version and the work
/// format's. A context of another version is refused.
pub const WORK_VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), "+work1");

/// What every item of one batch of work shares, sent once per batch.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct WorkContext {
    pub version: String,
    /// The stage being trained on (unstaged).
    pub scenario: Scenario,
    pub cfg: TrainConfig,
    /// The team that partners the islands' species, when the islands take partners.
    pub partners: Option<Partners>,
    /// The policies the teams of [`WorkItem::Teams`] name by index.
    pub pool: Vec<Policy>,
}

impl WorkContext {
    pub fn new(scenario: &Scenario, cfg: &TrainConfig) -> WorkContext {
        WorkContext {
            version: WORK_VERSION.into(),
            scenario: scenario.clone(),
            cfg: cfg.clone(),
            partners: None,
            pool: Vec::new(),
        }
    }

    /// The context as bytes (JSON, floats round-tripped exactly).
    pub fn to_bytes(&self) -> Vec<u8> {
        self.wire(&self.pool)
    }

    /// The context without its pool, and the pool's policies each as bytes of its own: what an
    /// executor that keeps policies by content (one copy of each, however many generations use
    /// it) sends. [`run_pooled_bytes`] puts them together again.
    pub fn to_split_bytes(&self) -> (Vec<u8>, Vec<Vec<u8>>) {
        let pool = self
            .pool
            .iter()
            .map(|p| serde_json::to_vec(p).expect("a policy serialises"))
            .collect();
        (self.wire(&[]), pool)
    }

    fn wire(&self, pool: &[Policy]) -> Vec<u8> {
        /// The context's fields, borrowed: the pool can be left out without a copy.
        #[derive(Serialize)]
        struct Wire<'a> {
            version: &'a str,
            scenario: &'a Scenario,
            cfg: &'a TrainConfig,
            partners: &'a Option<Partners>,
            pool: &'a [Policy],
        }
        serde_json::to_vec(&Wire {
            version: &self.version,
            scenario: &self.scenario,
            cfg: &self.cfg,
            partners: &self.partners,
            pool,
        })
        .expect("a context serialises")
    }

    /// A context from bytes, refusing another version's.
    pub fn from_bytes(bytes: &[u8]) -> Result<WorkContext, WorkError> {
        let ctx: WorkContext = serde_json::from_slice(bytes).map_err(WorkError::Decode)?;
        if ctx.version != WORK_VERSION {
            return Err(WorkError::Version {
                ours: WORK_VERSION.into(),
                theirs: ctx.version,
            });
        }
        Ok(ctx)
    }
}

/// A team as the mainland evaluates it: each agent's species and index into the pool.
pub type Team = Vec<(Species, usize)>;

/// One unit of a step's parallel work.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub enum WorkItem {
    /// An island candidate: its PPO updates, then its evaluation rollouts (beside the
    /// context's partners).
    Candidate(Box<Candidate>),
    /// Teams of the context's pool, each played on the episodes `seed..seed + episodes`.
    Teams {
        teams: Vec<Team>,
        episodes: usize,
        seed: u64,
    },
}

/// Per team: its team fitness, POIs visited and each species' credit, over its episodes.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TeamScores {
    pub fitness: Vec<f64>,
    pub visited: Vec<f64>,
    pub species: Vec<[f64; 3]>,
}

/// What an item gives.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub enum WorkResult {
    Trained(Box<Trained>),
    Teams(TeamScores),
    /// The item failed (a PPO error), its message.
    Failed(String),
}

impl WorkItem {
    /// Runs the item: a pure function of the item and `ctx`.
    pub fn run(self, ctx: &WorkContext) -> WorkResult {
        match self {
            WorkItem::Candidate(c) => match c.train(&ctx.scenario, &ctx.cfg, ctx.partners.as_ref())
            {
                Ok(t) => WorkResult::Trained(Box::new(t)),
                Err(e) => WorkResult::Failed(e.to_string()),
            },
            WorkItem::Teams {
                teams,
                episodes,
                seed,
            } => WorkResult::Teams(crate::mainland::score_teams(
                &ctx.scenario,
                &teams,
                &ctx.pool,
                episodes,
                seed,
            )),
        }
    }

    pub fn to_bytes(&self) -> Vec<u8> {
        serde_json::to_vec(self).expect("an item serialises")
    }

    pub fn from_bytes(bytes: &[u8]) -> Result<WorkItem, WorkError> {
        serde_json::from_slice(bytes).map_err(WorkError::Decode)
    }
}

impl WorkResult {
    pub fn to_bytes(&self) -> Vec<u8> {
        serde_json::to_vec(self).expect("a result serialises")
    }

    pub fn from_bytes(bytes: &[u8]) -> Result<WorkResult, WorkError> {
        serde_json::from_slice(bytes).map_err(WorkError::Decode)
    }
}

/// Runs one item given as bytes under a context given as bytes: what a remote worker does.
/// A worker runs many items of one context in a row, so the last contexts it decoded are kept,
/// by their bytes' hash, and decoded once.
pub fn run_bytes(context: &[u8], item: &[u8]) -> Result<Vec<u8>, WorkError> {
    run_pooled_bytes(context, &[], item)
}

/// [`run_bytes`] for a context sent without its pool ([`WorkContext::to_split_bytes`]): the
/// pool's policies given apart, each as its bytes, in the pool's order.
pub fn run_pooled_bytes(context: &[u8], pool: &[&[u8]], item: &[u8]) -> Result<Vec<u8>, WorkError> {
    let ctx = decoded(context, pool)?;
    Ok(WorkItem::from_bytes(item)?.run(&ctx).to_bytes())
}

/// The context of `bytes` (its pool `pool`'s policies when given apart), from the process's
/// cache of the last few, or decoded.
fn decoded(bytes: &[u8], pool: &[&[u8]]) -> Result<std::sync::Arc<WorkContext>, WorkError> {
    use std::hash::{Hash, Hasher};
    use std::sync::{Arc, Mutex};
    /// (hash, length, context), newest last: a step's islands context and a generation's.
    static CACHE: Mutex<Vec<(u64, usize, Arc<WorkContext>)>> = Mutex::new(Vec::new());
    let mut h = std::collections::hash_map::DefaultHasher::new();
    bytes.hash(&mut h);
    pool.hash(&mut h);
    let key = (
        h.finish(),
        bytes.len() + pool.iter().map(|p| p.len()).sum::<usize>(),
    );
    if let Some((_, _, ctx)) = CACHE
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .iter()
        .find(|(h, n, _)| (*h, *n) == key)
    {
        return Ok(ctx.clone());
    }
    let mut ctx = WorkContext::from_bytes(bytes)?;
    if !pool.is_empty() {
        if !ctx.pool.is_empty() {
            return Err(WorkError::Executor(
                "a context with a pool, and a pool given apart".into(),
            ));
        }
        ctx.pool = pool
            .iter()
            .map(|p| serde_json::from_slice(p).map_err(WorkError::Decode))
            .collect::<Result<_, _>>()?;
    }
    let ctx = Arc::new(ctx);
    let mut cache = CACHE.lock().unwrap_or_else(|e| e.into_inner());
    if cache.len() >= 2 {
        cache.remove(0);
    }
    cache.push((key.0, key.1, ctx.clone()));
    Ok(ctx)
}

/// Why work could not be exchanged or run.
#[derive(Debug, thiserror::Error)]
pub enum WorkError {
    #[error("work from mcaa {theirs}, this is {ours}: driver and workers must run one version")]
    Version { ours: String, theirs: String },
    #[error("undecodable work")]
    Decode(#[source] serde_json::Error),
    #[error("the executor failed: {0}")]
    Executor(String),
    #[error("a work item failed: {0}")]
    Item(String),
}

/// Where a step's work items run. Results must come back in item order.
pub trait Executor: Sync {
    fn run(&self, ctx: &WorkContext, items: Vec<WorkItem>) -> Result<Vec<WorkResult>, WorkError>;

    /// How many items it runs at once: how finely work is sliced (which changes no result).
    fn parallelism(&self) -> usize;
}

/// This process's threads (`par_map`): the default.
#[derive(Clone, Copy, Debug)]
pub struct Threads(pub usize);

impl Executor for Threads {
    fn run(&self, ctx: &WorkContext, items: Vec<WorkItem>) -> Result<Vec<WorkResult>, WorkError> {
        Ok(par_map(self.0, items, |item| item.run(ctx)))
    }

    fn parallelism(&self) -> usize {
        self.0.max(1)
    }
}

/// Threads, but every context, item and result through its bytes, as a remote executor sends
/// them (the pool's policies apart from the context, as one that keeps policies by content
/// does): a run on it equals the run on [`Threads`] only if nothing is lost on the way.
#[derive(Clone, Copy, Debug)]
pub struct OverTheWire(pub usize);

impl Executor for OverTheWire {
    fn run(&self, ctx: &WorkContext, items: Vec<WorkItem>) -> Result<Vec<WorkResult>, WorkError> {
        let (context, pool) = ctx.to_split_bytes();
        let pool: Vec<&[u8]> = pool.iter().map(Vec::as_slice).collect();
        let sent: Vec<Vec<u8>> = items.iter().map(WorkItem::to_bytes).collect();
        par_map(self.0, sent, |item| {
            run_pooled_bytes(&context, &pool, &item).and_then(|r| WorkResult::from_bytes(&r))
        })
        .into_iter()
        .collect()
    }

    fn parallelism(&self) -> usize {
        self.0.max(1)
    }
}
