//! [`Error`], every way the fleet crate refuses. A fleet file's refusal reads
//! ``fleet `SOURCE`: field `PATH`: REASON``, as a scenario's does, so that a lab sees which line
//! of which robot to fix; [`Error::field`] gives the path.

/// The fleet crate's result.
pub type Result<T, E = Error> = std::result::Result<T, E>;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A field holds what the fleet cannot use: its path (`robots[2].slot`) and why.
    #[error("fleet `{source_name}`: field `{field}`: {reason}")]
    Field {
        source_name: String,
        field: String,
        reason: String,
    },
    /// The text is not YAML.
    #[error("fleet `{source_name}`: field `(file)`: not YAML: {source}")]
    Yaml {
        source_name: String,
        source: yaml_rust2::ScanError,
    },
    /// The file cannot be read.
    #[error("fleet `{source_name}`: field `(file)`: cannot read: {source}")]
    Read {
        source_name: String,
        source: std::io::Error,
    },
    /// The fleet's scenario does not load.
    #[error("fleet `{source_name}`: field `scenario`: {source}")]
    Scenario {
        source_name: String,
        source: env_sim::Error,
    },
    /// The bundle and the fleet do not make a team: slots, POIs, a robot without a pose.
    #[error("fleet team: {reason}")]
    Team { reason: String },
    /// The bundle does not fit the fleet's scenario.
    #[error("fleet team: {source}")]
    Bundle { source: policies::Error },
    /// The fleet's episode cannot be built.
    #[error("fleet team: {source}")]
    Env { source: env_sim::Error },
}

impl Error {
    /// The path of the field refused, if a field was.
    pub fn field(&self) -> Option<&str> {
        match self {
            Error::Field { field, .. } => Some(field),
            Error::Scenario { .. } => Some("scenario"),
            Error::Yaml { .. } | Error::Read { .. } => Some("(file)"),
            Error::Team { .. } | Error::Bundle { .. } | Error::Env { .. } => None,
        }
    }
}
