//! PCA of trajectory descriptors: the islands' learnt behaviour space (nalgebra SVD).

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pca {
    pub mean: Vec<f32>,
    /// Principal axes, largest variance first, one row each.
    pub components: Vec<Vec<f32>>,
    /// The number of coordinates a projection has (zeros beyond the fitted axes).
    pub dims: usize,
}

impl Pca {
    /// Fits up to `k` components on `rows` (each a descriptor of the same length). With fewer
    /// than two rows there is no variance to explain and every projection is the origin.
    pub fn fit(rows: &[Vec<f32>], k: usize) -> Pca {
        let n = rows.len();
        if n == 0 {
            return Pca {
                mean: Vec::new(),
                components: Vec::new(),
                dims: k,
            };
        }
        let d = rows[0].len();
        let mut mean = vec![0.0f64; d];
        for r in rows {
            for (m, &v) in mean.iter_mut().zip(r) {
                *m += v as f64 / n as f64;
            }
        }
        if n < 2 {
            return Pca {
                mean: mean.iter().map(|&m| m as f32).collect(),
                components: Vec::new(),
                dims: k,
            };
        }
        let x = DMatrix::from_fn(n, d, |i, j| rows[i][j] as f64 - mean[j]);
        let svd = x.svd(false, true);
        let vt = svd.v_t.expect("V^T was asked for");
        let mut order: Vec<usize> = (0..svd.singular_values.len()).collect();
        order.sort_by(|&a, &b| svd.singular_values[b].total_cmp(&svd.singular_values[a]));
        let components = order
            .iter()
            .take(k.min(n - 1))
            .filter(|&&i| svd.singular_values[i] > 1e-9)
            .map(|&i| {
                let row: Vec<f32> = (0..d).map(|j| vt[(i, j)] as f32).collect();
                // A fixed sign (largest entry positive), so refits of similar data agree.
                let big = row
                    .iter()
                    .cloned()
                    .fold(0.0f32, |m, v| if v.abs() > m.abs() { v } else { m });
                if big < 0.0 {
                    row.iter().map(|v| -v).collect()
                } else {
                    row
                }
            })
            .collect();
        Pca {
            mean: mean.iter().map(|&m| m as f32).collect(),
            components,
            dims: k,
        }
    }

    pub fn project(&self, x: &[f32]) -> Vec<f32> {
        let mut out = vec![0.0f32; self.dims];
        for (o, c) in out.iter_mut().zip(&self.components) {
            *o = c
                .iter()
                .zip(x)
                .zip(&self.mean)
                .map(|((c, x), m)| c * (x - m))
                .sum();
        }
        out
    }
}

pub fn distance(a: &[f32], b: &[f32]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f32>()
        .sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points on the line y = 2x (plus a constant third coordinate): one component, along
    /// (1, 2, 0) / sqrt(5); the projection of (x, 2x, 7) is sqrt(5) (x - mean x).
    #[test]
    fn finds_the_axis_of_a_line() {
        let rows: Vec<Vec<f32>> = (0..10)
            .map(|i| vec![i as f32, 2.0 * i as f32, 7.0])
            .collect();
        let p = Pca::fit(&rows, 2);
        assert_eq!(p.components.len(), 1, "one direction has variance");
        let c = &p.components[0];
        let s = 5f32.sqrt();
        assert!(
            (c[0] - 1.0 / s).abs() < 1e-5 && (c[1] - 2.0 / s).abs() < 1e-5 && c[2].abs() < 1e-6,
            "{c:?}"
        );
        let y = p.project(&[6.0, 12.0, 7.0]);
        assert!((y[0] - s * 1.5).abs() < 1e-4 && y[1] == 0.0, "{y:?}");
    }

    #[test]
    fn degenerate_inputs_project_to_the_origin() {
        assert_eq!(Pca::fit(&[], 4).project(&[1.0, 2.0]), vec![0.0; 4]);
        assert_eq!(
            Pca::fit(&[vec![1.0, 2.0]], 4).project(&[3.0, 4.0]),
            vec![0.0; 4]
        );
    }
}
