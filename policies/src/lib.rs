//! Neural policies, batched inference, PPO and frozen team bundles (filled by the policies issue).
//!
//! This crate is a placeholder in the workspace layout only: it exports nothing yet, so nothing
//! can mistake it for a working component.
