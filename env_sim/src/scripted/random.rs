use super::TeamPolicy;
use crate::batch::{EnvBatch, StepOutput};
use crate::rng::EpisodeRng;
use crate::species::{ACTION_DIM, PerSpecies, Species};

/// Uniform random actions within each species' ranges.
pub struct RandomTeam {
    rng: EpisodeRng,
}

impl RandomTeam {
    pub fn new(seed: u64) -> Self {
        RandomTeam {
            rng: EpisodeRng::new(seed ^ 0x005E_ED0F_4A4D),
        }
    }
}

impl TeamPolicy for RandomTeam {
    fn reset(&mut self, _batch: &EnvBatch) {}

    fn act(&mut self, _batch: &EnvBatch, _out: &StepOutput, actions: &mut PerSpecies<Vec<f32>>) {
        for s in Species::ALL {
            let (lo, hi) = (s.action_low(), s.action_high());
            for (i, a) in actions[s].iter_mut().enumerate() {
                let c = i % ACTION_DIM;
                *a = self.rng.uniform(lo[c], hi[c]);
            }
        }
    }
}
