//! [`Error`], every way `env_sim` refuses: a scenario that does not load or does not check, a
//! batch that cannot be built or reset. One enum for the crate, as candle has one: each variant
//! carries typed fields (the scenario, the field path, the numbers), an underlying error (a
//! file's, the TOML parser's) stays reachable through [`std::error::Error::source`], and the
//! message is written from the fields when it is shown (a validation's reason is the only text
//! stored, and no error is flattened into a string).
//!
//! A scenario refusal reads ``scenario `SOURCE`: field `PATH`: REASON``; [`Error::field`] and
//! [`Error::reason`] give its two parts, which tests and callers match on.

use crate::scenario::PRESETS;

/// `env_sim`'s result.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// The old name of [`Error`] for batch errors (`EnvBatch::new`, `EnvBatch::reset`).
pub type BatchError = Error;
/// The old name of [`Error`] for scenario refusals (`Scenario::load`, `Scenario::from_toml`).
pub type ScenarioError = Error;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A scenario field holds a value the rules refuse: its TOML path (`pois[2].coupling`) and
    /// why. `source_name` is the preset name or file path the scenario came from.
    #[error("scenario `{source_name}`: field `{field}`: {reason}")]
    Field {
        source_name: String,
        field: String,
        reason: String,
    },
    /// The text is not a scenario: bad TOML, an unknown field, a wrong type. `field` names the
    /// key around the parser's position (`table.key (line N)`). The parser's error is boxed: it
    /// is large, and every `Result` of the crate would carry its size.
    #[error("scenario `{source_name}`: field `{field}`: {}", toml_reason(.source))]
    Toml {
        source_name: String,
        field: String,
        source: Box<toml::de::Error>,
    },
    /// Neither a preset name nor an existing file.
    #[error("scenario `{name}`: field `(scenario)`: {}", unknown_reason())]
    Unknown { name: String },
    /// The scenario file exists but cannot be read.
    #[error("scenario `{source_name}`: field `(file)`: cannot read: {source}")]
    Read {
        source_name: String,
        source: std::io::Error,
    },
    /// `Scenario::stage(index)` for a stage the scenario does not have (`index` 0-based).
    #[error("scenario `{scenario}`: field `stages`: {}", stage_reason(.index, .stages))]
    NoSuchStage {
        scenario: String,
        index: usize,
        /// How many stages the scenario has (0: none).
        stages: usize,
    },
    /// A batch of a staged scenario: each stage is its own scenario.
    #[error("scenario `{scenario}` has stages: pick one with Scenario::stage(n) first")]
    Staged { scenario: String },
    /// A batch of no episodes.
    #[error("a batch needs at least one episode")]
    NoEpisodes,
    /// `EnvBatch::reset` with another number of seeds than the batch has episodes.
    #[error("{seeds} seeds given for {episodes} episodes")]
    SeedCount { seeds: usize, episodes: usize },
}

fn toml_reason(e: &toml::de::Error) -> &str {
    e.message().trim()
}

fn unknown_reason() -> String {
    let names: Vec<&str> = PRESETS.iter().map(|(n, _)| *n).collect();
    format!("not a preset ({}) and no such file", names.join(", "))
}

fn stage_reason(index: &usize, stages: &usize) -> String {
    if *stages == 0 {
        format!(
            "stage {} asked for, but the scenario has no stages",
            index + 1
        )
    } else {
        format!(
            "stage {} asked for, but the scenario has {} stages",
            index + 1,
            stages
        )
    }
}

impl Error {
    /// A refused scenario field.
    pub(crate) fn refused(source_name: &str, field: impl Into<String>, reason: String) -> Error {
        Error::Field {
            source_name: source_name.into(),
            field: field.into(),
            reason,
        }
    }

    /// The preset name or file path of the refused scenario; `None` for a batch error.
    pub fn source_name(&self) -> Option<&str> {
        match self {
            Error::Field { source_name, .. }
            | Error::Toml { source_name, .. }
            | Error::Read { source_name, .. } => Some(source_name),
            Error::Unknown { name } => Some(name),
            Error::NoSuchStage { scenario, .. } => Some(scenario),
            Error::Staged { .. } | Error::NoEpisodes | Error::SeedCount { .. } => None,
        }
    }

    /// The field a scenario refusal names (`pois[0].coupling`, `(file)`, `(scenario)`,
    /// `stages`); `None` for a batch error.
    pub fn field(&self) -> Option<&str> {
        match self {
            Error::Field { field, .. } | Error::Toml { field, .. } => Some(field),
            Error::Unknown { .. } => Some("(scenario)"),
            Error::Read { .. } => Some("(file)"),
            Error::NoSuchStage { .. } => Some("stages"),
            Error::Staged { .. } | Error::NoEpisodes | Error::SeedCount { .. } => None,
        }
    }

    /// Why a scenario was refused, without the scenario and the field; `None` for a batch error.
    pub fn reason(&self) -> Option<String> {
        match self {
            Error::Field { reason, .. } => Some(reason.clone()),
            Error::Toml { source, .. } => Some(toml_reason(source).to_string()),
            Error::Unknown { .. } => Some(unknown_reason()),
            Error::Read { source, .. } => Some(format!("cannot read: {source}")),
            Error::NoSuchStage { index, stages, .. } => Some(stage_reason(index, stages)),
            Error::Staged { .. } | Error::NoEpisodes | Error::SeedCount { .. } => None,
        }
    }
}
