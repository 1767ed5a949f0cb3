//! The f32 fast path computes what candle computes, and a row's result never depends on its batch.

use candle_core::{Device, Tensor};
use env_sim::{Scenario, Species};
use policies::candle_net::TrainableMlp;
use policies::policy::{DEFAULT_HIDDEN, PolicySpec};
use policies::{Noise, Policy, Scratch};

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
    for (s, density) in [
        (Species::Rover, 0.5),
        (Species::Drone, 0.03),
        (Species::Comms, 0.5),
    ] {
        let mut p = Policy::new(
            PolicySpec::for_scenario(&scenario, s, &DEFAULT_HIDDEN),
            &mut noise,
        );
        // Larger last-layer weights than at init, so the outputs are not all near zero.
        for w in p.actor.layers.last_mut().unwrap().w.iter_mut() {
            *w *= 100.0;
        }
        let dim = p.spec.obs_dim;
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
