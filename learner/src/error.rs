//! The learner's one error type: what a run, its checkpoints, its outputs and the scoring of a
//! team can fail with. Every variant keeps the error it comes from as its `source`, so that a
//! caller printing the chain (`{:#}` with anyhow) reads "checkpoint PATH: unreadable: ...".

use crate::mcaa::{CHECKPOINT_VERSION, FAULT_CHECKPOINT};
use std::path::PathBuf;

/// A boxed error of a drawing backend (plotters' errors are generic over the backend).
pub type BoxedError = Box<dyn std::error::Error + Send + Sync + 'static>;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    Sim(#[from] env_sim::Error),
    #[error(transparent)]
    Policies(#[from] policies::Error),
    /// Work that an executor could not run or return ([`crate::Executor`]).
    #[error(transparent)]
    Work(#[from] crate::work::WorkError),
    /// A config file that does not parse or validate.
    #[error(transparent)]
    ConfigFile(#[from] crate::config::ConfigError),
    /// A config that does not validate ([`crate::TrainConfig::validate`]).
    #[error("invalid training config: field `{field}`: {reason}")]
    Config { field: String, reason: String },

    #[error("checkpoint {}", path.display())]
    CheckpointIo {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("checkpoint {}: unreadable", path.display())]
    CheckpointUnreadable {
        path: PathBuf,
        #[source]
        source: serde_json::Error,
    },
    #[error("checkpoint {}: the state does not serialise", path.display())]
    CheckpointEncode {
        path: PathBuf,
        #[source]
        source: serde_json::Error,
    },
    /// The state would not read back: chiefly a NaN or infinite float, which JSON cannot hold.
    #[error("checkpoint {}: the state would not read back, a NaN or infinite number? Not written", path.display())]
    CheckpointNotFinite {
        path: PathBuf,
        #[source]
        source: serde_json::Error,
    },
    #[error("checkpoint {}: the state does not read back as itself: not written", path.display())]
    CheckpointNotItself { path: PathBuf },
    #[error("checkpoint {}: checkpoint format {found} was written by another mcaa version (this one reads {CHECKPOINT_VERSION}): start a new run", path.display())]
    CheckpointVersion { path: PathBuf, found: u32 },
    /// The test hook [`FAULT_CHECKPOINT`] set to something it does not know.
    #[error("checkpoint {}: {FAULT_CHECKPOINT}={value}: expected partial, before-rename or after-rename, optionally :N", path.display())]
    FaultHook { path: PathBuf, value: String },

    /// A run's options refused before any work ([`crate::run::RunOptions`]).
    #[error("give --iterations N, --minutes M or both: training needs a budget")]
    NoBudget,
    #[error("--iterations must be at least 1")]
    ZeroIterations,
    #[error("--minutes must be a positive number, not {0}")]
    Minutes(f64),
    #[error("--save-every must be a number of seconds, 0 or more, not {0}")]
    SaveEvery(f64),
    #[error("--threads must be at least 1")]
    ZeroThreads,
    #[error("--stage-length must be at least 1")]
    ZeroStageLength,
    /// A new run asked where one is already.
    #[error("{} holds a run already: pass --resume to continue it, or choose another --out", checkpoint.display())]
    RunExists { checkpoint: PathBuf },
    /// `resume` without a readable checkpoint.
    #[error("--resume needs the checkpoint of an earlier `mcaa train --out` here")]
    NoCheckpoint {
        #[source]
        source: Box<Error>,
    },
    #[error("--resume: the checkpoint trains scenario `{checkpoint}`, not `{asked}`")]
    ResumeScenario { checkpoint: String, asked: String },
    #[error("--resume: the checkpoint's run has seed {checkpoint}, not {asked}")]
    ResumeSeed { checkpoint: u64, asked: u64 },
    #[error("--resume: the checkpoint's stages last {checkpoint} steps, not {asked}")]
    ResumeStageLength { checkpoint: u32, asked: u32 },
    #[error("--resume: {} differs from the checkpoint's config; a run keeps its config", config.display())]
    ResumeConfig { config: PathBuf },

    /// An output of a run (metrics, config copy, directory) that could not be written.
    #[error("cannot write {}", path.display())]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot create {}", path.display())]
    CreateDir {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot draw {}", path.display())]
    Plot {
        path: PathBuf,
        #[source]
        source: BoxedError,
    },
}

/// The learner's results.
pub type Result<T, E = Error> = std::result::Result<T, E>;
