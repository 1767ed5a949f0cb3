//! The f32 fast path computes what candle computes, and a row's result never depends on its batch.

use candle_core::{Device, Tensor};
use env_sim::{Scenario, Species};
use policies::TrainableMlp;
use policies::{DEFAULT_HIDDEN, PolicySpec};
use policies::{Features, Noise, Policy, Scratch, SlotIndex};

/// Observation-like rows: non-negative, mostly zeros for drones.
fn rows(n: usize, dim: usize, density: f32, noise: &mut Noise) -> Vec<f32> {
    (0..n * dim)
        .map(|_| {
            if noise.uniform() < density {
                noise.uniform() * 30.0
            } else {
                0.0
            }
        })
        .collect()
}

#[test]
fn fast_forward_matches_candle() {
    let scenario = Scenario::load("loose").unwrap();
    let mut noise = Noise::new(5);
    // Each species, and each with the slot code as one more input (the drone's sparse first
    // layer then has one more state value).
    for (s, density, slot_input) in [
        (Species::Rover, 0.5, false),
        (Species::Drone, 0.03, false),
        (Species::Comms, 0.5, false),
        (Species::Rover, 0.5, true),
        (Species::Drone, 0.03, true),
        (Species::Comms, 0.5, true),
    ] {
        let mut p = Policy::new(
            PolicySpec::for_scenario(&scenario, s, &DEFAULT_HIDDEN).with_slot_input(slot_input),
            &mut noise,
        );
        // Larger last-layer weights than at init, so the outputs are not all near zero.
        for w in p.actor.layers.last_mut().unwrap().w.iter_mut() {
            *w *= 100.0;
        }
        let dim = p.spec.input_dim();
        let n = 64;
        let obs = rows(n, dim, density, &mut noise);
        let mut fast = vec![0.0f32; n * 3];
        p.mean_batch(&obs, &mut fast, &mut Scratch::default());
        let net = TrainableMlp::from_mlp(&p.actor, &Device::Cpu).unwrap();
        let x: Vec<f32> = obs.iter().map(|v| v.ln_1p()).collect();
        let y = net
            .forward(&Tensor::from_slice(&x, (n, dim), &Device::Cpu).unwrap())
            .unwrap();
        let slow: Vec<f32> = y.flatten_all().unwrap().to_vec1().unwrap();
        let worst = fast
            .iter()
            .zip(&slow)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        assert!(worst <= 1e-5, "{s}: fast and candle differ by {worst}");
        assert!(
            slow.iter().any(|v| v.abs() > 0.1),
            "{s}: outputs are not trivially small"
        );
    }
}

#[test]
fn a_row_is_the_same_alone_or_in_a_batch() {
    let scenario = Scenario::load("loose").unwrap();
    let mut noise = Noise::new(6);
    let p = Policy::new(
        PolicySpec::for_scenario(&scenario, Species::Drone, &DEFAULT_HIDDEN),
        &mut noise,
    );
    let dim = p.spec.obs_dim;
    let obs = rows(50, dim, 0.05, &mut noise);
    let mut all = vec![0.0f32; 50 * 3];
    p.act_batch(&obs, &mut all, &mut Scratch::default());
    for r in [0, 17, 49] {
        let mut one = [0.0f32; 3];
        p.act_batch(
            &obs[r * dim..(r + 1) * dim],
            &mut one,
            &mut Scratch::default(),
        );
        assert_eq!(
            one.map(f32::to_bits),
            [all[r * 3], all[r * 3 + 1], all[r * 3 + 2]].map(f32::to_bits)
        );
    }
    // Actions lie in the drone's ranges.
    for a in all.chunks(3) {
        assert!(
            (-2.0..=2.0).contains(&a[0])
                && (-2.0..=2.0).contains(&a[1])
                && (1.0..=3.0).contains(&a[2])
        );
    }
}

/// Policies of every species with both feature maps, outputs pushed away from zero.
fn test_policies(noise: &mut Noise) -> Vec<(Policy, f32)> {
    let scenario = Scenario::load("loose").unwrap();
    let mut out = Vec::new();
    for (s, density) in [
        (Species::Rover, 0.5),
        (Species::Drone, 0.03),
        (Species::Comms, 0.5),
    ] {
        for f in [Features::Log1p, Features::Log1pSensors] {
            let mut p = Policy::new(
                PolicySpec::for_scenario(&scenario, s, &DEFAULT_HIDDEN).with_features(f),
                noise,
            );
            for w in p.actor.layers.last_mut().unwrap().w.iter_mut() {
                *w *= 100.0;
            }
            out.push((p, density));
        }
    }
    out
}

/// The blocked kernel gives every row exactly the bits of the one-row reference, for batch
/// sizes that fill whole blocks, leave a remainder, or are a single row.
#[test]
fn blocked_kernel_is_bit_identical_to_one_row_at_a_time_for_any_batch() {
    let mut noise = Noise::new(8);
    for (p, density) in test_policies(&mut noise) {
        let dim = p.spec.obs_dim;
        let obs = rows(64, dim, density, &mut noise);
        let map = p.spec.input_map();
        let mut reference = vec![0.0f32; 64 * 3];
        let mut scratch = Scratch::default();
        for r in 0..64 {
            p.actor.forward_row_reference(
                &obs[r * dim..(r + 1) * dim],
                map,
                &mut scratch,
                &mut reference[r * 3..(r + 1) * 3],
            );
        }
        for n in [1usize, 7, 64] {
            let mut got = vec![0.0f32; n * 3];
            p.mean_batch(&obs[..n * dim], &mut got, &mut scratch);
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(
                bits(&got),
                bits(&reference[..n * 3]),
                "{} {:?}, batch {n}",
                p.spec.species,
                p.spec.features
            );
        }
    }
}

/// Actions computed on two threads (each its half of the rows) equal those of one thread.
#[test]
fn actions_are_the_same_on_one_or_two_threads() {
    let mut noise = Noise::new(9);
    for (p, density) in test_policies(&mut noise) {
        let dim = p.spec.obs_dim;
        let obs = rows(30, dim, density, &mut noise);
        let mut one = vec![0.0f32; 30 * 3];
        p.act_batch(&obs, &mut one, &mut Scratch::default());
        let mut two = vec![0.0f32; 30 * 3];
        let (a, b) = two.split_at_mut(13 * 3);
        std::thread::scope(|s| {
            s.spawn(|| p.act_batch(&obs[..13 * dim], a, &mut Scratch::default()));
            s.spawn(|| p.act_batch(&obs[13 * dim..], b, &mut Scratch::default()));
        });
        assert_eq!(
            one.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            two.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
        );
    }
}

/// `log1p-sensors`: sensor channels through log(1 + x), energy and position as 2x - 1; `log1p`:
/// everything through log(1 + x). Worked by hand on a rover's 27 values.
#[test]
fn feature_maps_by_hand() {
    let scenario = Scenario::load("loose").unwrap();
    let spec = PolicySpec::for_scenario(&scenario, Species::Rover, &DEFAULT_HIDDEN);
    let log1p = spec.clone().with_features(Features::Log1p).input_map();
    let sensors = spec.with_features(Features::Log1pSensors).input_map();
    assert_eq!(sensors.sensors, 24, "4 quadrants x 6 channels");
    let e = std::f32::consts::E;
    // A density of e - 1 maps to 1 in both.
    assert!((log1p.apply(5, e - 1.0) - 1.0).abs() < 1e-6);
    assert!((sensors.apply(5, e - 1.0) - 1.0).abs() < 1e-6);
    assert_eq!(sensors.apply(3, 0.0), 0.0, "an empty channel stays 0");
    // Energy (index 24) at 0.25 and x (25) at 1.0, y (26) at 0.5.
    assert_eq!(sensors.apply(24, 0.25), -0.5);
    assert_eq!(sensors.apply(25, 1.0), 1.0);
    assert_eq!(sensors.apply(26, 0.5), 0.0);
    assert_eq!(log1p.apply(25, 1.0), 2.0f32.ln());
    let drone = PolicySpec::for_scenario(&scenario, Species::Drone, &DEFAULT_HIDDEN)
        .with_features(Features::Log1pSensors)
        .input_map();
    assert_eq!(drone.sensors, 900, "15 x 15 cells x 4 channels");
    assert_eq!(drone.apply(899, 0.0), 0.0);
    assert_eq!(drone.apply(900, 1.0), 1.0);
}

/// A robot's policy refuses an observation of the wrong length instead of acting on a part.
#[test]
fn act_refuses_a_wrong_length_observation() {
    let scenario = Scenario::load("loose").unwrap();
    let p = Policy::new(
        PolicySpec::for_scenario(&scenario, Species::Comms, &DEFAULT_HIDDEN),
        &mut Noise::new(1),
    );
    let mut scratch = Scratch::default();
    let slot = SlotIndex { index: 0, count: 4 };
    let err = p
        .act(&[0.0; 26], slot, 0, &mut Default::default(), &mut scratch)
        .unwrap_err();
    assert_eq!((err.expected, err.got), (27, 26));
    assert!(err.to_string().contains("27 values, got 26"), "{err}");
    assert!(
        p.act(&[0.0; 28], slot, 0, &mut Default::default(), &mut scratch)
            .is_err()
    );
    let a = p
        .act(&[0.5; 27], slot, 0, &mut Default::default(), &mut scratch)
        .unwrap();
    let mut batch = [0.0; 3];
    p.act_batch(&[0.5; 27], &mut batch, &mut scratch);
    assert_eq!(a, batch.to_vec());
}

#[test]
fn a_row_of_inputs_is_the_map_of_each_value() {
    // Runs of zeros (skipped eight at a time), lone values, and rows whose length is not a
    // multiple of eight, under both feature maps: the same bits as mapping each value.
    let mut noise = Noise::new(17);
    for features in [Features::Log1p, Features::Log1pSensors] {
        for (dim, sensors) in [(27, 24), (903, 900), (5, 3)] {
            let map = policies::InputMap { sensors, features };
            for density in [0.0, 0.05, 0.5, 1.0] {
                let row = rows(1, dim, density, &mut noise);
                let mut got = Vec::new();
                map.extend(&mut got, &row);
                let want: Vec<u32> = row
                    .iter()
                    .enumerate()
                    .map(|(i, &v)| map.apply(i, v).to_bits())
                    .collect();
                assert_eq!(got.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), want);
            }
        }
    }
}
