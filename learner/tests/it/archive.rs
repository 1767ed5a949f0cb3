//! The archive alone: the lambda rule, capacity, re-projection and coverage.

use learner::Pca;
use learner::{Archive, Entry, Insert};
use policies::PolicySpec;
use policies::{Noise, Policy};

fn entry(bc: [f32; 2], reward: f64) -> Entry {
    let spec = PolicySpec {
        species: env_sim::Species::Rover,
        obs_dim: 3,
        act_dim: 2,
        hidden: vec![2],
        low: vec![-1.0; 2],
        high: vec![1.0; 2],
        features: Default::default(),
        slot_input: false,
        slot_cell: None,
        slot_pack: None,
        slot_offset: false,
        memory: Default::default(),
    };
    Entry {
        policy: Policy::new(spec, &mut Noise::new(1)),
        descriptor: bc.to_vec(),
        bc: bc.to_vec(),
        reward,
    }
}

#[test]
fn lambda_rule_adds_far_policies_and_keeps_the_better_of_near_ones() {
    let mut a = Archive::default();
    assert_eq!(
        a.insert(entry([0.0, 0.0], 1.0), 0.5, 10),
        Insert::Added,
        "an empty archive takes anything"
    );
    // Distance 0.6 > lambda 0.5: a new region.
    assert_eq!(a.insert(entry([0.6, 0.0], 0.1), 0.5, 10), Insert::Added);
    // Distance 0.3 from (0.6, 0) (and 0.9 from the origin): near; reward 0.5 beats 0.1.
    assert_eq!(
        a.insert(entry([0.9, 0.0], 0.5), 0.5, 10),
        Insert::Replaced(1)
    );
    assert_eq!(a.entries[1].bc, vec![0.9, 0.0]);
    // Distance 0.4 from the origin entry whose reward 1.0 is higher: rejected.
    assert_eq!(a.insert(entry([0.0, 0.4], 0.9), 0.5, 10), Insert::Rejected);
    // Exactly lambda away is not farther than lambda: it competes with its neighbour, and a
    // tie in reward keeps the incumbent.
    assert_eq!(a.insert(entry([0.0, 0.5], 1.0), 0.5, 10), Insert::Rejected);
    assert_eq!(a.len(), 2);
}

#[test]
fn past_capacity_the_lowest_reward_leaves() {
    let mut a = Archive::default();
    for (i, r) in [3.0, 1.0, 2.0].into_iter().enumerate() {
        a.insert(entry([i as f32 * 10.0, 0.0], r), 1.0, 2);
    }
    let rewards: Vec<f64> = a.entries.iter().map(|e| e.reward).collect();
    assert_eq!(rewards, vec![3.0, 2.0]);
}

#[test]
fn reprojection_follows_a_refitted_pca_and_coverage_counts_cells() {
    let mut a = Archive::default();
    for x in [0.0f32, 1.0, 2.0, 3.0] {
        let mut e = entry([x, 2.0 * x], 0.0);
        e.bc = vec![0.0, 0.0];
        a.entries.push(e);
    }
    assert_eq!(a.coverage(0.5), 1, "all at the origin before re-projection");
    let rows: Vec<Vec<f32>> = a.entries.iter().map(|e| e.descriptor.clone()).collect();
    let pca = Pca::fit(&rows, 2);
    a.reproject(&pca);
    // Along the one axis, the points are sqrt(5) apart: (x - 1.5) sqrt(5).
    let first: Vec<f32> = a.entries.iter().map(|e| e.bc[0]).collect();
    for (k, v) in first.iter().enumerate() {
        assert!(
            (v - (k as f32 - 1.5) * 5f32.sqrt()).abs() < 1e-4,
            "{first:?}"
        );
    }
    assert_eq!(a.coverage(0.5), 4);
    assert_eq!(
        a.coverage(100.0),
        2,
        "cells of side 100 split only at the origin"
    );
}
