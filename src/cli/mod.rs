/// `mcaa agent`: the command line of `mcaa-agent`, the same file in both binaries.
#[path = "../../nodes/src/bin/mcaa-agent/args.rs"]
pub mod agent;
pub mod bag;
pub mod demo;
pub mod experiment;
pub mod fleet;
pub mod keystore;
pub mod launch;
pub mod plot;
pub mod ppo;
pub mod record;
pub mod replay;
pub mod simulate;
pub mod stats;
pub mod train;
