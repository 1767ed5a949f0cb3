//! Properties that hold for any seed and any actions, however wild.

use env_sim::{EnvBatch, EnvState, Scenario, Species, TeamSpec};
use proptest::prelude::*;

fn preset(name: &str) -> Scenario {
    if name == "ring" {
        return ring();
    }
    Scenario::load(name).unwrap().stage(0).unwrap()
}

/// Low-power POIs in a ring just outside the start square: rovers' detection draws happen on
/// most steps, so the per-episode RNG is exercised.
fn ring() -> Scenario {
    let positions: Vec<String> = (0..12)
        .map(|k| {
            let a = k as f32 * std::f32::consts::TAU / 12.0;
            format!("[{}, {}]", 25.0 + 7.5 * a.cos(), 25.0 + 7.5 * a.sin())
        })
        .collect();
    let text = format!(
        "name = \"ring\"\nteam = {{ rovers = 6, drones = 1, comms = 2 }}\n\
         [[pois]]\ncount = 12\nvalue = 10.0\nlow_power = true\npositions = [{}]\n",
        positions.join(", ")
    );
    Scenario::from_toml(&text, "ring").unwrap()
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
        fill_actions(&batch, actions, &mut act);
        batch.step(&act, &mut out);
        check(&batch, &out);
    }
    batch
}

/// The actions of the batch's current step: each agent's depends only on (step, species, its
/// index in its episode), never on the batch around it.
fn fill_actions(batch: &EnvBatch, actions: &[f32], act: &mut env_sim::PerSpecies<Vec<f32>>) {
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
}

fn scenarios() -> impl Strategy<Value = &'static str> {
    prop_oneof![
        Just("loose"),
        Just("tight-3"),
        Just("classic"),
        Just("adapt"),
        Just("ring")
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
            assert_eq!(st.team_fitness, st.pois.iter().map(|p| p.best_score as f64).sum::<f64>());
            // The scores recomputed from the state alone (what `bag eval` does) are the
            // batch's: each best is the running max of them, to the bit.
            let scores = st.poi_scores(s.require_comms);
            for (k, p) in st.pois.iter().enumerate() {
                let before = prev.as_ref().map_or(0.0, |q| q.pois[k].best_score);
                assert_eq!(p.best_score.to_bits(), before.max(scores[k]).to_bits(), "POI {k} at step {}", st.step);
            }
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

    /// A recorded state's observations ([`EnvState::observe`], what a fleet computes from poses)
    /// are the batch's, bit for bit, for every agent of every episode of a batch of mixed
    /// teams, on every state; and no agent past the state's is observed.
    #[test]
    fn a_states_observations_are_the_batchs(
        name in scenarios(),
        seed in any::<u64>(),
        actions in prop::collection::vec(wild_action(), 1..48),
        other in (0usize..6, 0usize..4, 0usize..4),
    ) {
        let s = preset(name);
        let teams = vec![TeamSpec::new(other.0 + 1, other.1, other.2), s.team];
        play(&s, teams, &[seed ^ 3, seed], &actions, |b, out| {
            for e in 0..b.episodes() {
                let st = b.snapshot(e, 0);
                let mut k = 0;
                for sp in Species::ALL {
                    let dim = b.obs_dim(sp);
                    for i in b.range(sp, e) {
                        let want: Vec<u32> = out.obs[sp][i * dim..(i + 1) * dim].iter().map(|x| x.to_bits()).collect();
                        let got: Vec<u32> = st.observe(&s, k).unwrap().iter().map(|x| x.to_bits()).collect();
                        assert_eq!(got, want, "episode {e}, {} on state {}", st.agents[k].agent_id, st.step);
                        k += 1;
                    }
                }
                assert_eq!(st.observe(&s, k), None);
            }
        });
    }

    /// `step_to` the positions `step` reaches is `step`, bit for bit (the observations, rewards
    /// and every state), and `step_to` elsewhere puts the active agents there, clamped into
    /// the world.
    #[test]
    fn stepping_to_the_positions_a_step_reaches_is_that_step(
        name in scenarios(),
        seed in any::<u64>(),
        actions in prop::collection::vec(wild_action(), 1..48),
        shift in (-60.0f32..60.0, -60.0f32..60.0),
    ) {
        let s = preset(name);
        let mut by_step = Vec::new();
        let stepped = play(&s, vec![s.team], &[seed], &actions, |b, out| {
            by_step.push((serde_json::to_string(&b.snapshot(0, 0)).unwrap(), format!("{out:?}")));
        });
        // The same actions again, each step taken to where `step` went.
        let mut batch = EnvBatch::new(&s, vec![s.team]).unwrap();
        let mut out = batch.new_output();
        let mut act = batch.new_actions();
        batch.reset(&[seed], &mut out).unwrap();
        let mut t = 0;
        while !batch.is_done() {
            let mut twin = batch.clone();
            let mut twin_out = twin.new_output();
            fill_actions(&batch, &actions, &mut act);
            twin.step(&act, &mut twin_out);
            let reached = env_sim::PerSpecies::from_fn(|sp| {
                let a = twin.agents(sp);
                a.x.iter().zip(&a.y).map(|(&x, &y)| [x, y]).collect::<Vec<_>>()
            });
            // An elsewhere: where the active agents go when told, clamped.
            let mut other = batch.clone();
            let mut other_out = other.new_output();
            let away = env_sim::PerSpecies::from_fn(|sp| {
                reached[sp].iter().map(|&[x, y]| [x + shift.0, y + shift.1]).collect::<Vec<_>>()
            });
            other.step_to(&act, &away, &mut other_out);
            for sp in Species::ALL {
                let a = other.agents(sp);
                for i in 0..a.x.len() {
                    if a.active[i] {
                        let want = [away[sp][i][0].clamp(0.0, s.world.width), away[sp][i][1].clamp(0.0, s.world.height)];
                        prop_assert_eq!([a.x[i], a.y[i]], want);
                    }
                }
            }
            batch.step_to(&act, &reached, &mut out);
            t += 1;
            prop_assert_eq!(
                (serde_json::to_string(&batch.snapshot(0, 0)).unwrap(), format!("{out:?}")),
                by_step[t].clone(),
                "state {}", t
            );
        }
        prop_assert_eq!(batch.episode_score(0), stepped.episode_score(0));
    }

    /// `reset_to` the seed's own start positions is `reset`, bit for bit; `reset_to` elsewhere
    /// starts the agents there (clamped into the world), with the seed's POIs.
    #[test]
    fn resetting_to_the_seeds_start_is_reset(
        name in scenarios(),
        seed in any::<u64>(),
        shift in (-60.0f32..60.0, -60.0f32..60.0),
    ) {
        let s = preset(name);
        let mut batch = EnvBatch::new(&s, vec![s.team]).unwrap();
        let mut out = batch.new_output();
        batch.reset(&[seed], &mut out).unwrap();
        let start = env_sim::PerSpecies::from_fn(|sp| {
            let a = batch.agents(sp);
            a.x.iter().zip(&a.y).map(|(&x, &y)| [x, y]).collect::<Vec<_>>()
        });
        let mut again = EnvBatch::new(&s, vec![s.team]).unwrap();
        let mut again_out = again.new_output();
        again.reset_to(&[seed], &start, &mut again_out).unwrap();
        prop_assert_eq!(
            (serde_json::to_string(&again.snapshot(0, 0)).unwrap(), format!("{again_out:?}")),
            (serde_json::to_string(&batch.snapshot(0, 0)).unwrap(), format!("{out:?}"))
        );
        let away = env_sim::PerSpecies::from_fn(|sp| {
            start[sp].iter().map(|&[x, y]| [x + shift.0, y + shift.1]).collect::<Vec<_>>()
        });
        again.reset_to(&[seed], &away, &mut again_out).unwrap();
        for sp in Species::ALL {
            let a = again.agents(sp);
            for i in 0..a.x.len() {
                let want = [away[sp][i][0].clamp(0.0, s.world.width), away[sp][i][1].clamp(0.0, s.world.height)];
                prop_assert_eq!([a.x[i], a.y[i]], want);
            }
        }
        prop_assert_eq!(&again.pois().x, &batch.pois().x);
        prop_assert_eq!(&again.pois().y, &batch.pois().y);
        // Observing the same state again writes the same observations.
        let mut seen = again_out.clone();
        for sp in Species::ALL {
            seen.obs[sp].fill(-7.0);
        }
        again.reobserve(&mut seen);
        prop_assert_eq!(format!("{:?}", seen.obs), format!("{:?}", again_out.obs));
    }

    /// The same scenario, seed and actions give the same bytes; and an episode does not depend on
    /// which other episodes share its batch, nor on its place in it (a DDS run of one episode
    /// equals the batched run): every species' observations and rewards, the state and the credit,
    /// bit for bit.
    #[test]
    fn deterministic_and_independent_of_the_batch(
        name in scenarios(),
        seed in any::<u64>(),
        actions in prop::collection::vec(-3.0f32..11.0, 1..32),
        place in 0usize..3,
        others in prop::collection::vec((0usize..6, 0usize..4, 0usize..4, any::<u64>()), 2),
    ) {
        let s = preset(name);
        // Everything episode `e` shows on each state, floats as bits.
        let trace = |teams: Vec<TeamSpec>, seeds: &[u64], e: usize| {
            let mut v: Vec<(String, Vec<u32>)> = Vec::new();
            let b = play(&s, teams, seeds, &actions, |b, out| {
                let mut bits = Vec::new();
                for sp in Species::ALL {
                    let dim = b.obs_dim(sp);
                    let r = b.range(sp, e);
                    bits.extend(out.obs[sp][r.start * dim..r.end * dim].iter().map(|x| x.to_bits()));
                    bits.extend(out.reward[sp][r].iter().map(|x| x.to_bits()));
                }
                v.push((serde_json::to_string(&b.snapshot(e, 0)).unwrap(), bits));
            });
            let credit = b.individual_fitness(e);
            (v, format!("{credit:?}"))
        };
        let a = trace(vec![s.team], &[seed], 0);
        let b = trace(vec![s.team], &[seed], 0);
        let first_difference = |x: &[(String, Vec<u32>)], y: &[(String, Vec<u32>)]| {
            x.iter().zip(y).position(|(p, q)| p != q)
        };
        prop_assert_eq!(a.0.len(), b.0.len());
        prop_assert_eq!(first_difference(&a.0, &b.0), None, "same inputs, different states");
        prop_assert_eq!(&a.1, &b.1);
        // The same episode at `place` among others of other teams and seeds.
        let mut teams: Vec<TeamSpec> = others.iter().map(|&(r, d, c, _)| TeamSpec::new(r + 1, d, c)).collect();
        let mut seeds: Vec<u64> = others.iter().map(|o| o.3).collect();
        teams.insert(place, s.team);
        seeds.insert(place, seed);
        let c = trace(teams, &seeds, place);
        prop_assert_eq!(first_difference(&a.0, &c.0), None, "the batch changed the episode");
        prop_assert_eq!(&a.1, &c.1, "the batch changed the credit");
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
}

/// POIs are uniform over the world outside the start square: the horizontal band beside the
/// square (|y - cy| <= 5, |x - cx| > 5) holds 400 of the 2400 square units, 1/6 of them.
#[test]
fn pois_are_uniform_outside_the_start_square() {
    let s = preset("loose");
    let n = 500;
    let b = play(
        &s,
        vec![s.team; n],
        &(0..n as u64).collect::<Vec<_>>(),
        &[0.0],
        |_, _| {},
    );
    let (mut band, mut all) = (0usize, 0usize);
    for k in 0..b.pois().x.len() {
        let (x, y) = (b.pois().x[k], b.pois().y[k]);
        all += 1;
        if (y - 25.0).abs() <= 5.0 && (x - 25.0).abs() > 5.0 {
            band += 1;
        }
    }
    let p = 1.0 / 6.0;
    let sd = (p * (1.0 - p) / all as f64).sqrt();
    let rate = band as f64 / all as f64;
    assert!(
        (rate - p).abs() < 5.0 * sd,
        "band holds {rate}, want {p} (sd {sd})"
    );
}
