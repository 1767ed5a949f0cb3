//! Team bundles: round trips, and every kind of bad file refused with a message, never a panic.

use env_sim::{PerSpecies, Scenario, Species};
use policies::{BundleError, TeamBundle};
use policies::{DEFAULT_HIDDEN, PolicySpec};
use policies::{Noise, Policy};
use proptest::prelude::*;

fn policy(scenario: &Scenario, s: Species, seed: u64) -> Policy {
    Policy::new(
        PolicySpec::for_scenario(scenario, s, &DEFAULT_HIDDEN),
        &mut Noise::new(seed),
    )
}

/// loose's default team: 10 rovers sharing policy 0 except rover_9 on policy 1, drones on 2,
/// comms on 3.
fn loose_bundle() -> TeamBundle {
    let s = Scenario::load("loose").unwrap();
    let policies = vec![
        policy(&s, Species::Rover, 1),
        policy(&s, Species::Rover, 2),
        policy(&s, Species::Drone, 3),
        policy(&s, Species::Comms, 4),
    ];
    let mut rovers = vec![0; 10];
    rovers[9] = 1;
    TeamBundle::new(
        "loose",
        "test-run",
        policies,
        PerSpecies([rovers, vec![2; 6], vec![3; 4]]),
    )
    .unwrap()
}

#[test]
fn round_trip_is_exact() {
    let b = loose_bundle();
    let again = TeamBundle::from_bytes(&b.to_bytes()).unwrap();
    assert_eq!(again, b);
    assert_eq!(again.team(), env_sim::TeamSpec::new(10, 6, 4));
    assert_eq!(again.meta.slots[9].agent_id, "rover_9");
    assert_eq!(again.meta.slots[9].policy, 1);
    assert_eq!(again.meta.run_id, "test-run");
    let dir = std::env::temp_dir().join(format!("mcaa-bundle-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("team.safetensors");
    b.save(&p).unwrap();
    assert_eq!(TeamBundle::load(&p).unwrap(), b);
    assert!(
        !p.with_extension("safetensors.tmp").exists(),
        "the temporary file is renamed away"
    );
    std::fs::remove_dir_all(&dir).ok();
    b.check_fits(&Scenario::load("loose").unwrap()).unwrap();
}

#[test]
fn truncated_and_random_files_are_refused() {
    let bytes = loose_bundle().to_bytes();
    for cut in [0, 7, 100, bytes.len() / 2, bytes.len() - 1] {
        match TeamBundle::from_bytes(&bytes[..cut]) {
            Err(BundleError::Corrupt(e)) => assert!(!e.to_string().is_empty()),
            other => panic!("cut at {cut}: {other:?}"),
        }
    }
    let mut noise = Noise::new(9);
    let random: Vec<u8> = (0..4096).map(|_| (noise.uniform() * 256.0) as u8).collect();
    assert!(matches!(
        TeamBundle::from_bytes(&random),
        Err(BundleError::Corrupt(_))
    ));
    let e = TeamBundle::load(std::path::Path::new("/nonexistent/team.safetensors")).unwrap_err();
    assert!(
        e.to_string().contains("/nonexistent/team.safetensors"),
        "{e}"
    );
}

#[test]
fn a_safetensors_file_without_our_metadata_is_refused() {
    let data = [0u8; 16];
    let view =
        safetensors::tensor::TensorView::new(safetensors::Dtype::F32, vec![4], &data).unwrap();
    let bytes = safetensors::serialize([("x", view)], None).unwrap();
    let e = TeamBundle::from_bytes(&bytes).unwrap_err();
    assert!(matches!(e, BundleError::NoMetadata), "{e}");
    assert!(e.to_string().contains("not an mcaa team bundle"));
}

#[test]
fn wrong_format_version_is_refused() {
    let mut b = loose_bundle();
    b.meta.format_version = 2;
    let e = TeamBundle::from_bytes(&b.to_bytes()).unwrap_err();
    assert!(matches!(e, BundleError::FormatVersion { found: 2 }), "{e}");
    assert!(e.to_string().contains("version 2") && e.to_string().contains("reads version 1"));
}

#[test]
fn a_bundle_of_other_sizes_does_not_fit() {
    let paper = Scenario::from_toml(
        "name = \"paper\"\nobserve_position = false\n[[pois]]\ncount = 4\nvalue = 10.0\n",
        "paper",
    )
    .unwrap();
    let p = policy(&paper, Species::Rover, 1);
    let b = TeamBundle::new(
        "paper",
        "r",
        vec![p],
        PerSpecies([vec![0; 3], vec![], vec![]]),
    )
    .unwrap();
    b.check_fits(&paper).unwrap();
    let e = b.check_fits(&Scenario::load("loose").unwrap()).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("25") && msg.contains("27") && msg.contains("loose"),
        "{msg}"
    );
}

#[test]
fn inconsistent_contents_are_refused() {
    // Tensors that do not have the shape the metadata names.
    let mut b = loose_bundle();
    b.meta.policies[0].spec.obs_dim = 25;
    let err = TeamBundle::from_bytes(&b.to_bytes()).unwrap_err();
    assert!(
        err.to_string()
            .contains("has shape [27, 64], its metadata says [25, 64]"),
        "{err}"
    );
    // Non-finite weights.
    let mut b = loose_bundle();
    b.policies[2].actor.layers[1].b[0] = f32::NAN;
    let err = TeamBundle::from_bytes(&b.to_bytes()).unwrap_err();
    assert!(err.to_string().contains("non-finite"), "{err}");
    // A slot that names a missing policy, and one driven by another species.
    let mut b = loose_bundle();
    b.meta.slots[0].policy = 7;
    let err = TeamBundle::from_bytes(&b.to_bytes()).unwrap_err();
    assert!(err.to_string().contains("names policy 7"), "{err}");
    let mut b = loose_bundle();
    b.meta.slots[0].policy = 2;
    let err = TeamBundle::from_bytes(&b.to_bytes()).unwrap_err();
    assert!(
        err.to_string().contains("driven by a drone policy"),
        "{err}"
    );
    // Malformed metadata JSON.
    let data = [0u8; 4];
    let view =
        safetensors::tensor::TensorView::new(safetensors::Dtype::F32, vec![1], &data).unwrap();
    let meta =
        std::collections::HashMap::from([("mcaa.bundle".to_string(), "{broken".to_string())]);
    let bytes = safetensors::serialize([("x", view)], Some(meta)).unwrap();
    let err = TeamBundle::from_bytes(&bytes).unwrap_err();
    assert!(matches!(err, BundleError::BadMetadata(_)), "{err}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    /// Any corruption of a valid file gives a bundle or an error, never a panic.
    #[test]
    fn flipped_bytes_never_panic(flips in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..8)) {
        let mut bytes = loose_bundle().to_bytes();
        for (i, v) in flips {
            let k = i.index(bytes.len());
            bytes[k] ^= v | 1;
        }
        let _ = TeamBundle::from_bytes(&bytes);
    }
}
