//! What can go wrong with a bag, said so that a user knows what to do next.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum BagError {
    #[error("{0}: no such bag (a rosbag2 directory or an .mcap file)")]
    NotFound(PathBuf),
    #[error("{0}: empty: no .mcap file, or a file of zero bytes")]
    Empty(PathBuf),
    #[error("{0}: not an MCAP file (it does not start with the MCAP magic)")]
    NotMcap(PathBuf),
    #[error(
        "{0}: truncated: the recording did not finish (no summary at the end); \
         `mcaa bag recover` rebuilds it from the complete chunks"
    )]
    Truncated(PathBuf),
    #[error("{0}: damaged: {1}")]
    Corrupt(PathBuf, String),
    #[error("{0} exists and is not empty: a bag is never written over another")]
    Exists(PathBuf),
    #[error("{0}: {1}")]
    Io(PathBuf, std::io::Error),
    #[error("cannot encode a {what} message: {source}")]
    Encode {
        what: String,
        #[source]
        source: msgs::Error,
    },
    #[error("the bag writer {0}: the bag holds what it was given before")]
    WriterStopped(&'static str),
    #[error("{}: its scenario: {source}", path.display())]
    Scenario {
        path: PathBuf,
        #[source]
        source: env_sim::Error,
    },
    #[error("nothing to draw: the episode has no states")]
    NoStates,
    /// plotters' errors are generic over their backend: what they said is kept as text.
    #[error("cannot draw {path}: {reason}")]
    Draw { path: PathBuf, reason: String },
    #[error("topic {0} was first recorded as {1}, not {2}")]
    TypeClash(String, String, String),
    #[error("{0}: {1}")]
    Mcap(PathBuf, mcap::McapError),
    /// Returned by a caller's callback to stop reading early; not a failure.
    #[error("stopped")]
    Stopped,
}

impl BagError {
    pub(crate) fn io<P: Into<PathBuf>>(
        path: P,
    ) -> impl FnOnce(std::io::Error) -> BagError + use<P> {
        let path = path.into();
        move |e| BagError::Io(path, e)
    }
}
