//! Properties that hold for any seed and any actions, however wild.

use env_sim::{EnvBatch, EnvState, PerSpecies, Scenario, Species, TeamSpec};
use proptest::prelude::*;

fn preset(name: &str) -> Scenario {
    Scenario::load(name).unwrap().stage(0).unwrap()
}

/// Actions far outside the ranges, and non-finite ones, must be handled like clamped ones.
fn wild_action() -> impl Strategy<Value = f32> {
    prop_oneof![
        8 => -5.0f32..12.0,
        1 => Just(f32::NAN),
        1 => Just(f32::INFINITY),
        1 => Just(f32::NEG_INFINITY),
    ]
}

fn play(
    scenario: &Scenario,
    teams: Vec<TeamSpec>,
    seeds: &[u64],
    actions: &[f32],
    mut check: impl FnMut(&EnvBatch, &env_sim::StepOutput),
) -> EnvBatch {
    let mut batch = EnvBatch::new(scenario, teams).unwrap();
    let mut out = batch.new_output();
    let mut act = batch.new_actions();
    batch.reset(seeds, &mut out).unwrap();
    check(&batch, &out);
    while !batch.is_done() {
        // Each agent's action depends only on (step, species, its index in its episode), never
        // on the batch around it.
        let t = batch.t() as usize;
        for s in Species::ALL {
            for e in 0..batch.episodes() {
                let r = batch.range(s, e);
                for i in r.clone() {
                    for c in 0..3 {
                        let key = t * 31 + s.index() * 7 + (i - r.start) * 3 + c;
                        act[s][i * 3 + c] = actions[key % actions.len()];
                    }
                }
            }
        }
        batch.step(&act, &mut out);
        check(&batch, &out);
    }
    batch
}

fn scenarios() -> impl Strategy<Value = &'static str> {
    prop_oneof![
        Just("loose"),
        Just("tight-3"),
        Just("classic"),
        Just("adapt")
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn invariants_hold_for_any_actions(
        name in scenarios(),
        seed in any::<u64>(),
        actions in prop::collection::vec(wild_action(), 1..64),
    ) {
        let s = preset(name);
        let (w, h) = (s.world.width, s.world.height);
        let mut prev: Option<EnvState> = None;
        play(&s, vec![s.team; 2], &[seed, seed ^ 1], &actions, |b, out| {
            let st = b.snapshot(0, 0);
            for (i, a) in st.agents.iter().enumerate() {
                assert!((0.0..=w).contains(&a.x) && (0.0..=h).contains(&a.y), "{a:?} left the world");
                assert!(a.energy >= 0.0 && a.energy <= 1.0, "{a:?} energy");
                if let Some(p) = &prev {
                    let before = &p.agents[i];
                    assert!(a.energy <= before.energy, "energy never comes back");
                    if !before.active {
                        assert!(!a.active, "inactive for good");
                        assert_eq!((a.x, a.y), (before.x, before.y), "an inactive agent never moves");
                    }
                    if before.settled {
                        assert!(a.settled && (a.x, a.y) == (before.x, before.y), "settled for good");
                    }
                }
            }
            for (k, p) in st.pois.iter().enumerate() {
                assert!(p.best_score >= 0.0 && p.value >= 0.0);
                if let Some(prev) = &prev {
                    let before = &prev.pois[k];
                    assert!(p.best_score >= before.best_score, "best is a running max");
                    assert!(p.detected || !before.detected, "detection is for good");
                    if p.timed {
                        assert_eq!(p.value, (before.value - 1.0).max(0.0), "a timed POI loses one per step");
                    } else {
                        assert_eq!(p.value, before.value);
                    }
                }
            }
            assert!(st.team_fitness >= 0.0);
            // Inactive agents earn nothing and sense nothing.
            for sp in Species::ALL {
                let dim = b.obs_dim(sp);
                for i in b.range(sp, 0) {
                    if !b.agents(sp).active[i] {
                        assert_eq!(out.reward[sp][i], 0.0);
                        assert!(out.obs[sp][i * dim..(i + 1) * dim].iter().all(|&v| v == 0.0));
                    }
                    assert!(out.reward[sp][i].is_finite() && out.reward[sp][i] >= 0.0);
                }
            }
            prev = Some(st);
        });
    }

    /// The same scenario, seed and actions give the same bytes; and an episode does not depend on
    /// which other episodes share its batch (a DDS run of one episode equals the batched run).
    #[test]
    fn deterministic_and_independent_of_the_batch(
        name in scenarios(),
        seed in any::<u64>(),
        actions in prop::collection::vec(-3.0f32..11.0, 1..32),
    ) {
        let s = preset(name);
        let states = |teams: Vec<TeamSpec>, seeds: &[u64]| {
            let mut v = Vec::new();
            play(&s, teams, seeds, &actions, |b, out| {
                v.push((serde_json::to_string(&b.snapshot(0, 0)).unwrap(), out.obs[Species::Rover][..b.obs_dim(Species::Rover)].to_vec()));
            });
            v
        };
        let a = states(vec![s.team], &[seed]);
        let b = states(vec![s.team], &[seed]);
        let first_difference = |x: &[(String, Vec<f32>)], y: &[(String, Vec<f32>)]| {
            x.iter().zip(y).position(|(p, q)| p != q)
        };
        prop_assert_eq!(a.len(), b.len());
        prop_assert_eq!(first_difference(&a, &b), None, "same inputs, different states");
        // The same episode beside another one, of another team and seed.
        let c = states(vec![s.team, TeamSpec::new(3, 1, 2)], &[seed, seed.wrapping_add(99)]);
        prop_assert_eq!(first_difference(&a, &c), None, "the batch changed the episode");
    }
}

#[test]
fn different_seeds_place_differently() {
    let s = preset("loose");
    let b1 = play(&s, vec![s.team], &[1], &[0.0], |_, _| {});
    let b2 = play(&s, vec![s.team], &[2], &[0.0], |_, _| {});
    assert_ne!(b1.pois().x, b2.pois().x);
    // POIs lie outside the central start square, agents inside it.
    for b in [&b1, &b2] {
        for k in 0..b.n_pois() {
            let (x, y) = (b.pois().x[k], b.pois().y[k]);
            assert!((x - 25.0).abs() > 5.0 || (y - 25.0).abs() > 5.0);
        }
    }
    let fresh = EnvBatch::uniform(&s, s.team, 1).unwrap();
    let mut out = fresh.new_output();
    let mut fresh = fresh;
    fresh.reset(&[3], &mut out).unwrap();
    for sp in Species::ALL {
        let a = fresh.agents(sp);
        for i in 0..a.x.len() {
            assert!((a.x[i] - 25.0).abs() <= 5.0 && (a.y[i] - 25.0).abs() <= 5.0);
        }
    }
    let _ = PerSpecies::from_fn(|s| s.name());
}
