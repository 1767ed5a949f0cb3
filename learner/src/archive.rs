//! The island archive: policies placed in the behaviour space, inserted by the lambda rule.

use crate::pca::{Pca, distance};
use policies::Policy;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    pub policy: Policy,
    /// Raw trajectory descriptor (kept so the archive can be re-projected after a PCA refit).
    pub descriptor: Vec<f32>,
    /// Behaviour characterisation: the descriptor projected on the current PCA.
    pub bc: Vec<f32>,
    /// Agent reward: mean dense reward per agent and step.
    pub reward: f64,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Insert {
    /// Farther than lambda from every archived policy: a new region of behaviour space.
    Added,
    /// Within lambda of entry `i` and better: it took that entry's place.
    Replaced(usize),
    /// Within lambda of a better policy.
    Rejected,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Archive {
    pub entries: Vec<Entry>,
}

impl Archive {
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Algorithm 1, lines 8-13; then, past `capacity`, the lowest agent reward leaves.
    pub fn insert(&mut self, entry: Entry, lambda: f32, capacity: usize) -> Insert {
        let nearest = self
            .entries
            .iter()
            .enumerate()
            .map(|(i, e)| (i, distance(&e.bc, &entry.bc)))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        let outcome = match nearest {
            None => {
                self.entries.push(entry);
                Insert::Added
            }
            Some((_, d)) if d > lambda => {
                self.entries.push(entry);
                Insert::Added
            }
            Some((i, _)) if entry.reward > self.entries[i].reward => {
                self.entries[i] = entry;
                Insert::Replaced(i)
            }
            Some(_) => Insert::Rejected,
        };
        while self.entries.len() > capacity {
            let worst = (0..self.entries.len())
                .min_by(|&a, &b| self.entries[a].reward.total_cmp(&self.entries[b].reward))
                .unwrap();
            self.entries.remove(worst);
        }
        outcome
    }

    pub fn reproject(&mut self, pca: &Pca) {
        for e in &mut self.entries {
            e.bc = pca.project(&e.descriptor);
        }
    }

    /// Behaviour-space coverage: the number of distinct cells of side `cell` that the archive's
    /// policies occupy in the plane of the first two components.
    pub fn coverage(&self, cell: f32) -> usize {
        let cell = cell.max(1e-6);
        let mut cells: Vec<(i64, i64)> = self
            .entries
            .iter()
            .map(|e| {
                let c = |k: usize| (e.bc.get(k).copied().unwrap_or(0.0) / cell).floor() as i64;
                (c(0), c(1))
            })
            .collect();
        cells.sort_unstable();
        cells.dedup();
        cells.len()
    }

    pub fn policies(&self) -> impl Iterator<Item = &Policy> {
        self.entries.iter().map(|e| &e.policy)
    }
}
