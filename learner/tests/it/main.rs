//! learner's integration tests, one binary (one link) for all: the archive, the config, the
//! islands, the mainland, the whole loop.

mod archive;
mod baselines;
mod common;
mod config;
mod island;
mod mainland;
mod mcaa;
