//! env_sim's integration tests, one binary (one link) for all: the rules on hand-laid worlds,
//! properties over any actions, the island rewards, the scenario files.

mod common;
mod equations;
mod properties;
mod reward;
mod scenarios;
