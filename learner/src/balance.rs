//! Team balancing (eq. 1-3): mu = softmax(w), moved by a policy-gradient step on the species'
//! fitness with an entropy term.

use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TeamBalance {
    /// One weight per species (rover, drone, comms); mu = softmax(w). Starts at 0 (uniform).
    pub w: Vec<f64>,
}

impl TeamBalance {
    pub fn uniform(species: usize) -> Self {
        TeamBalance {
            w: vec![0.0; species],
        }
    }

    /// Weights whose softmax is `mu` (normalised; a share of 0 becomes a weight 40 below the
    /// largest, a share of about 4e-18).
    pub fn from_mu(mu: &[f64]) -> Self {
        let total: f64 = mu.iter().sum();
        TeamBalance {
            w: mu.iter().map(|m| (m / total).ln().max(-40.0)).collect(),
        }
    }

    /// Malthusian RL's re-allocation: mu = softmax(f / (temperature max |f|)), whatever mu was.
    pub fn reallocate(&mut self, f: &[f64], temperature: f64) {
        let scale = f.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        self.w = f
            .iter()
            .map(|fi| {
                if scale > 0.0 {
                    fi / scale / temperature
                } else {
                    0.0
                }
            })
            .collect();
    }

    pub fn mu(&self) -> Vec<f64> {
        softmax(&self.w)
    }

    /// Eq. 3: w <- w + alpha J^T (f - nu log mu), J = diag(mu) - mu mu^T, with f divided by its
    /// largest magnitude so that alpha means the same in every scenario. Returns the step taken.
    pub fn update(&mut self, f: &[f64], alpha: f64, nu: f64) -> Vec<f64> {
        let scale = f.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let normalised: Vec<f64> = f
            .iter()
            .map(|fi| if scale > 0.0 { fi / scale } else { 0.0 })
            .collect();
        self.step(&normalised, alpha, nu)
    }

    /// Eq. 3 on an already normalised f. Under `species_fitness = "team"`, f_i is the team
    /// fitness seen by a member of species i, all close to the mean team fitness: dividing by
    /// the largest |f_i| would leave differences of a few percent and mu would never move. As
    /// J annihilates constants (J 1 = 0), f can instead be centred on the generation's mean team
    /// fitness and divided by its standard deviation, which keeps exactly the direction of the
    /// gradient of the expected team fitness in the units of its noise.
    pub fn update_standardised(
        &mut self,
        f: &[f64],
        mean: f64,
        sd: f64,
        alpha: f64,
        nu: f64,
    ) -> Vec<f64> {
        let z: Vec<f64> = f
            .iter()
            .map(|fi| if sd > 0.0 { (fi - mean) / sd } else { 0.0 })
            .collect();
        self.step(&z, alpha, nu)
    }

    fn step(&mut self, normalised: &[f64], alpha: f64, nu: f64) -> Vec<f64> {
        let mu = self.mu();
        let g: Vec<f64> = normalised
            .iter()
            .zip(&mu)
            .map(|(fi, m)| fi - nu * m.ln())
            .collect();
        // J is symmetric, so J^T g = J g: (J g)_i = mu_i g_i - mu_i (mu . g).
        let dot: f64 = mu.iter().zip(&g).map(|(m, x)| m * x).sum();
        let step: Vec<f64> = mu
            .iter()
            .zip(&g)
            .map(|(m, x)| alpha * (m * x - m * dot))
            .collect();
        for (w, s) in self.w.iter_mut().zip(&step) {
            *w += s;
        }
        step
    }
}

pub fn softmax(w: &[f64]) -> Vec<f64> {
    let max = w.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let e: Vec<f64> = w.iter().map(|x| (x - max).exp()).collect();
    let sum: f64 = e.iter().sum();
    e.iter().map(|x| x / sum).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One update by hand. w = (0, 0, 0): mu = (1/3, 1/3, 1/3); f = (6, 3, 0) normalised by 6:
    /// (1, 0.5, 0); log mu = -ln 3 = -1.098612 each, so g = f' + 0.01 ln 3 = (1.010986,
    /// 0.510986, 0.010986). mu . g = 0.510986. (J g)_i = mu_i (g_i - 0.510986) =
    /// (0.166667, 0, -0.166667); times alpha 0.05: (0.0083333, 0, -0.0083333).
    #[test]
    fn one_update_by_hand() {
        let mut b = TeamBalance::uniform(3);
        let step = b.update(&[6.0, 3.0, 0.0], 0.05, 0.01);
        let want = [0.05 / 6.0, 0.0, -0.05 / 6.0];
        for (s, w) in step.iter().zip(want) {
            assert!((s - w).abs() < 1e-12, "{step:?}");
        }
        // The entropy term alone pushes a skewed mu back towards uniform.
        let mut skewed = TeamBalance {
            w: vec![2.0, 0.0, 0.0],
        };
        let before = skewed.mu()[0];
        skewed.update(&[0.0, 0.0, 0.0], 0.5, 1.0);
        assert!(skewed.mu()[0] < before);
        // The Jacobian's rows sum to zero: the step never changes the sum of w.
        let s: f64 = b.update(&[1.0, 7.0, 2.0], 0.3, 0.01).iter().sum();
        assert!(s.abs() < 1e-12);
    }

    /// "team" species fitness, standardised by hand: f = (8, 10, 5.5), mean 7, sd 2 give
    /// z = (0.5, 1.5, -0.75); mu uniform, mu . z = 1.25 / 3 = 0.416667; the step is
    /// alpha mu_i (z_i - 0.416667) = 0.1 / 3 x (0.083333, 1.083333, -1.166667).
    #[test]
    fn standardised_update_by_hand() {
        let mut b = TeamBalance::uniform(3);
        let step = b.update_standardised(&[8.0, 10.0, 5.5], 7.0, 2.0, 0.1, 0.0);
        let want = [
            0.1 / 3.0 * 0.083333333,
            0.1 / 3.0 * 1.083333333,
            -0.1 / 3.0 * 1.166666667,
        ];
        for (s, w) in step.iter().zip(want) {
            assert!((s - w).abs() < 1e-9, "{step:?}");
        }
        // Adding a constant to f (or to its mean) changes nothing: J annihilates constants.
        let mut c = TeamBalance::uniform(3);
        let shifted = c.update_standardised(&[108.0, 110.0, 105.5], 7.0, 2.0, 0.1, 0.0);
        for (a, b) in step.iter().zip(&shifted) {
            assert!((a - b).abs() < 1e-9);
        }
        // No spread, no information: no step.
        let mut d = TeamBalance::uniform(3);
        assert_eq!(
            d.update_standardised(&[1.0, 2.0, 3.0], 2.0, 0.0, 0.1, 0.0),
            vec![0.0; 3]
        );
    }

    #[test]
    fn mu_is_a_distribution() {
        let b = TeamBalance {
            w: vec![1000.0, -3.0, 2.0],
        };
        let mu = b.mu();
        assert!((mu.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(mu.iter().all(|m| m.is_finite() && *m >= 0.0));
    }
}
