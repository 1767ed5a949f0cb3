//! The same networks as candle variables, for gradients.

use crate::mlp::Mlp;
use candle_core::{DType, Device, Result, Tensor, Var};

/// An [`Mlp`] whose weights are candle variables; `write_back` copies them into the f32 net that
/// rollouts use.
pub struct TrainableMlp {
    pub ws: Vec<Var>,
    pub bs: Vec<Var>,
}

impl TrainableMlp {
    pub fn from_mlp(mlp: &Mlp, device: &Device) -> Result<TrainableMlp> {
        let mut ws = Vec::new();
        let mut bs = Vec::new();
        for l in &mlp.layers {
            ws.push(Var::from_tensor(&Tensor::from_slice(
                &l.w,
                (l.inputs, l.outputs),
                device,
            )?)?);
            bs.push(Var::from_tensor(&Tensor::from_slice(
                &l.b, l.outputs, device,
            )?)?);
        }
        Ok(TrainableMlp { ws, bs })
    }

    /// `x` is already transformed (`log(1 + obs)`), one row per sample.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let last = self.ws.len() - 1;
        let mut h = x.clone();
        for (l, (w, b)) in self.ws.iter().zip(&self.bs).enumerate() {
            h = h.matmul(w.as_tensor())?.broadcast_add(b.as_tensor())?;
            if l != last {
                h = h.tanh()?;
            }
        }
        Ok(h)
    }

    pub fn vars(&self) -> Vec<Var> {
        self.ws.iter().chain(&self.bs).cloned().collect()
    }

    pub fn write_back(&self, mlp: &mut Mlp) -> Result<()> {
        for (l, (w, b)) in mlp.layers.iter_mut().zip(self.ws.iter().zip(&self.bs)) {
            l.w = w
                .as_tensor()
                .to_dtype(DType::F32)?
                .flatten_all()?
                .to_vec1()?;
            l.b = b.as_tensor().to_vec1()?;
        }
        Ok(())
    }
}
