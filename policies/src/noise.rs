//! Seeded Gaussian noise for sampling actions, mutating weights and initialising networks.

use env_sim::EpisodeRng;

/// A seeded stream of standard normal and uniform numbers (Box-Muller on the episode RNG, which
/// is pinned in `env_sim`, so a seed means the same numbers on every build).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Noise {
    rng: EpisodeRng,
    spare: Option<f32>,
}

impl Noise {
    pub fn new(seed: u64) -> Self {
        Noise {
            rng: EpisodeRng::new(seed),
            spare: None,
        }
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f32 {
        self.rng.next_f32()
    }

    /// Uniform integer in 0..n.
    pub fn below(&mut self, n: usize) -> usize {
        ((self.rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 * n as f64) as usize % n.max(1)
    }

    pub fn normal(&mut self) -> f32 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        // 1 - u keeps the logarithm's argument in (0, 1].
        let u1 = 1.0 - self.rng.next_f32() as f64;
        let u2 = self.rng.next_f32() as f64;
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        self.spare = Some((r * s) as f32);
        (r * c) as f32
    }

    /// A new stream derived from this one, for work that must not disturb it.
    pub fn fork(&mut self) -> Noise {
        Noise::new(self.rng.next_u64())
    }

    /// Fisher-Yates shuffle.
    pub fn shuffle<T>(&mut self, xs: &mut [T]) {
        for i in (1..xs.len()).rev() {
            let j = self.below(i + 1);
            xs.swap(i, j);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_has_unit_moments() {
        let mut n = Noise::new(3);
        let xs: Vec<f64> = (0..200_000).map(|_| n.normal() as f64).collect();
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64;
        assert!(
            mean.abs() < 0.01 && (var - 1.0).abs() < 0.02,
            "mean {mean}, var {var}"
        );
    }

    #[test]
    fn below_covers_its_range() {
        let mut n = Noise::new(1);
        let mut seen = [0usize; 5];
        for _ in 0..5000 {
            seen[n.below(5)] += 1;
        }
        assert!(seen.iter().all(|&c| c > 800), "{seen:?}");
    }
}
