//! The emitter and the island's scheduler alone.

mod common;

use env_sim::{Scenario, Species};
use learner::archive::Archive;
use learner::island::{Emitter, Island};
use policies::Noise;

#[test]
fn emitter_proposes_a_retrained_variant_of_an_archived_policy() {
    let scenario = Scenario::load("loose").unwrap();
    let cfg = common::tiny();
    let island = Island::new(&scenario, Species::Rover, &cfg, Noise::new(3));
    let archive: &Archive = &island.archive;
    let emitter = Emitter {
        cfg: &cfg.islands,
        ppo: &cfg.ppo,
    };
    let a = emitter
        .ask(&scenario, archive, &mut None, &mut Noise::new(9))
        .unwrap();
    let b = emitter
        .ask(&scenario, archive, &mut None, &mut Noise::new(9))
        .unwrap();
    assert_eq!(a, b, "the same noise proposes the same policy");
    assert_eq!(a.spec, archive.entries[0].policy.spec);
    assert!(archive.policies().all(|p| *p != a), "the proposal is new");
}

#[test]
fn island_starts_with_its_population_in_a_fitted_behaviour_space() {
    let scenario = Scenario::load("loose").unwrap();
    let cfg = common::tiny();
    let island = Island::new(&scenario, Species::Drone, &cfg, Noise::new(4));
    assert_eq!(island.archive.len(), cfg.islands.population);
    assert_eq!(
        island.pca.components.len(),
        (cfg.islands.population - 1).min(cfg.islands.pca_components)
    );
    for e in &island.archive.entries {
        assert_eq!(
            e.descriptor.len(),
            scenario.steps as usize * learner::descriptor::FEATURES
        );
        assert_eq!(e.bc, island.pca.project(&e.descriptor));
        assert!(
            e.descriptor
                .iter()
                .all(|v| v.is_finite() && *v >= 0.0 && *v <= 1.0 + 1e-4),
            "normalised features"
        );
    }
    // Fresh random policies behave differently: the archive spans more than a point.
    assert!(island.archive.coverage(1e-3) > 1);
}

#[test]
fn qd_iterations_account_for_every_candidate_and_comms_keep_one_policy() {
    let scenario = Scenario::load("loose").unwrap();
    let cfg = common::tiny();
    let mut rovers = Island::new(&scenario, Species::Rover, &cfg, Noise::new(5));
    let r = rovers.qd_iterations(&scenario, &cfg).unwrap();
    assert_eq!(r.added + r.replaced + r.rejected, cfg.islands.qd_iterations);
    assert_eq!(rovers.archive.len(), cfg.islands.population + r.added);

    let mut comms = Island::new(&scenario, Species::Comms, &cfg, Noise::new(6));
    assert_eq!(comms.archive.len(), 1);
    let before = comms.archive.entries[0].policy.clone();
    comms.qd_iterations(&scenario, &cfg).unwrap();
    assert_eq!(comms.archive.len(), 1);
    assert_ne!(comms.archive.entries[0].policy, before, "PPO changed it");
    let pop: Vec<_> = (0..5).map(|_| before.clone()).collect();
    let _ = comms.replace_population(&scenario, pop, &cfg.islands);
    assert_eq!(comms.archive.len(), 1, "refinement keeps one comms policy");
}
