//! The crate's one error type, [`Error`], as candle has one: every fallible call of `policies`
//! (PPO's trainer and island worlds, the frozen team bundles) returns it, with the cause kept as
//! a typed field and, where another library's error is the cause, as its `source()`, so that a
//! caller can match on what went wrong and a report can walk the chain. `PpoError` and
//! `BundleError`, the two types it replaces, remain as aliases of it.
//!
//! [`ObsLengthError`] stays a small value of its own: it is what a robot's agent node gets back
//! from [`crate::Policy::act`] (no allocation, `Eq`, fields to log), and it converts into
//! [`Error`] by `?`.

use crate::bundle::{FORMAT_VERSION, META_KEY};
use crate::policy::PolicySpec;
use env_sim::Species;
use std::path::PathBuf;

/// What went wrong in `policies`.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A PPO hyperparameter out of range: the field's name and why (`PpoConfig::validate`).
    #[error("PPO config: field `{field}`: {reason}")]
    Config { field: String, reason: String },
    /// The island's batch of worlds could not be built or reset.
    #[error(transparent)]
    Batch(#[from] env_sim::BatchError),
    /// The scenario could not give its first stage, which the island world is made from.
    #[error("policy does not fit the island: {0}")]
    IslandStage(#[source] env_sim::ScenarioError),
    /// A policy whose spec differs from the one the island gives its species.
    #[error("policy does not fit the island: policy {policy:?}, island {island:?}")]
    IslandSpec {
        policy: Box<PolicySpec>,
        island: Box<PolicySpec>,
    },
    /// A tensor operation of the candle backend or the curiosity module failed.
    #[cfg(feature = "train")]
    #[error("tensor: {0}")]
    Candle(#[from] candle_core::Error),
    /// A bundle file that cannot be read.
    #[error("cannot read bundle {}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// Bytes that are not a safetensors file.
    #[error("not a valid safetensors file (truncated or corrupt): {0}")]
    Corrupt(#[source] safetensors::SafeTensorError),
    /// A safetensors file without a bundle's metadata.
    #[error("no `{META_KEY}` metadata: this safetensors file is not an mcaa team bundle")]
    NoMetadata,
    /// A bundle's metadata that is not the JSON of one.
    #[error("bundle metadata is malformed: {0}")]
    BadMetadata(#[source] serde_json::Error),
    /// A bundle of another format version.
    #[error("bundle format version {found}; this build reads version {FORMAT_VERSION}")]
    FormatVersion { found: u32 },
    /// A bundle whose tensors and metadata do not make one team; the reason names the part.
    #[error("bundle is inconsistent: {0}")]
    Invalid(String),
    /// A valid bundle that does not fit a scenario (or a batch's teams).
    #[error("bundle does not fit scenario `{scenario}`: {reason}")]
    Mismatch { scenario: String, reason: String },
    /// An observation of the wrong length.
    #[error(transparent)]
    ObsLength(#[from] ObsLengthError),
}

/// An observation of the wrong length for a policy.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("a {species} observation has {expected} values, got {got}")]
pub struct ObsLengthError {
    pub species: Species,
    pub expected: usize,
    pub got: usize,
}
