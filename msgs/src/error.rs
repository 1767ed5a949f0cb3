//! The one error of this crate: bytes that are not a message, and messages that are not a state.

/// What can go wrong between bytes, messages and states.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{0} bytes is shorter than the 4-byte CDR header")]
    TooShort(usize),
    #[error("unknown CDR encapsulation {0:02x} {1:02x} (only plain CDR, 00 00 or 00 01, is read)")]
    Encapsulation(u8, u8),
    #[error("bad CDR payload: {0}")]
    Payload(#[source] cdr_encoding::Error),
    #[error("agent {agent_id}: unknown species {species} (the wire knows 0, 1 and 2)")]
    UnknownSpecies { agent_id: String, species: u8 },
}
