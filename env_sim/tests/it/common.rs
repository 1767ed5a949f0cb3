//! Small hand-laid worlds for the equation tests.
#![allow(dead_code)]

use env_sim::{EnvBatch, PerSpecies, Scenario, StepOutput};

/// A scenario from TOML text that must be valid.
pub fn scenario(toml: &str) -> Scenario {
    Scenario::from_toml(toml, "test").unwrap_or_else(|e| panic!("{e}"))
}

/// One episode of `scenario` reset on seed 0.
pub fn one_episode(scenario: &Scenario) -> (EnvBatch, StepOutput, PerSpecies<Vec<f32>>) {
    let mut batch = EnvBatch::uniform(scenario, scenario.team, 1).unwrap();
    let mut out = batch.new_output();
    let actions = batch.new_actions();
    batch.reset(&[0], &mut out).unwrap();
    (batch, out, actions)
}

pub fn assert_close(got: f32, want: f32, what: &str) {
    assert!(
        (got - want).abs() <= 1e-5 * want.abs().max(1.0),
        "{what}: got {got}, want {want}"
    );
}
