//! Adam (PyTorch's `torch.optim.Adam`, no weight decay, no AMSGrad) and global-norm gradient
//! clipping (`torch.nn.utils.clip_grad_norm_`), on the host.
//!
//! candle-nn's `AdamW` is not used: its default weight decay is 0.01 (SB3's Adam has none) and
//! its moments cannot be read out for checkpoints. Here the moments are plain vectors saved with
//! the policy, so a resumed run continues with them.

use candle_core::{Tensor, Var};
use serde::{Deserialize, Serialize};

use crate::error::{Result, RlError};

/// Adam's hyperparameters and state.
#[derive(Debug, Clone, PartialEq)]
pub struct Adam {
    /// Learning rate.
    pub lr: f64,
    /// β₁.
    pub beta1: f64,
    /// β₂.
    pub beta2: f64,
    /// ε (added to `sqrt(v̂)`).
    pub eps: f64,
    /// Number of steps taken.
    pub step: u64,
    /// First moments, one vector per parameter (flattened).
    pub m: Vec<Vec<f32>>,
    /// Second moments, one vector per parameter (flattened).
    pub v: Vec<Vec<f32>>,
}

/// Adam's scalar state, for the checkpoint manifest (the moments go to a tensor file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AdamMeta {
    /// Steps taken.
    pub step: u64,
}

impl Adam {
    /// Zero moments for parameters of the given element counts.
    pub fn new(sizes: &[usize], lr: f64, beta1: f64, beta2: f64, eps: f64) -> Self {
        Self {
            lr,
            beta1,
            beta2,
            eps,
            step: 0,
            m: sizes.iter().map(|&n| vec![0.0; n]).collect(),
            v: sizes.iter().map(|&n| vec![0.0; n]).collect(),
        }
    }

    /// One Adam step on `vars` with gradients `grads` (flattened, same order).
    pub fn step(&mut self, vars: &[Var], grads: &[Vec<f32>]) -> Result<()> {
        if vars.len() != self.m.len() || grads.len() != self.m.len() {
            return Err(RlError::Config(format!(
                "Adam has {} parameters, got {} variables and {} gradients",
                self.m.len(),
                vars.len(),
                grads.len()
            )));
        }
        self.step += 1;
        let bc1 = 1.0 - self.beta1.powi(self.step as i32);
        let bc2 = 1.0 - self.beta2.powi(self.step as i32);
        let step_size = (self.lr / bc1) as f32;
        let bc2_sqrt = bc2.sqrt() as f32;
        let (b1, b2, eps) = (self.beta1 as f32, self.beta2 as f32, self.eps as f32);
        for (i, var) in vars.iter().enumerate() {
            let mut p = var.as_tensor().flatten_all()?.to_vec1::<f32>()?;
            let (m, v, g) = (&mut self.m[i], &mut self.v[i], &grads[i]);
            for k in 0..p.len() {
                m[k] = b1 * m[k] + (1.0 - b1) * g[k];
                v[k] = b2 * v[k] + (1.0 - b2) * g[k] * g[k];
                let denom = v[k].sqrt() / bc2_sqrt + eps;
                p[k] -= step_size * m[k] / denom;
            }
            var.set(&Tensor::from_vec(p, var.shape(), var.device())?)?;
        }
        Ok(())
    }
}

/// The gradients of `loss` with respect to `vars`, flattened (zeros for a variable `loss`
/// does not depend on).
pub fn gradients(loss: &Tensor, vars: &[Var]) -> Result<Vec<Vec<f32>>> {
    let store = loss.backward()?;
    vars.iter()
        .map(|v| match store.get(v.as_tensor()) {
            Some(g) => Ok(g.flatten_all()?.to_vec1::<f32>()?),
            None => Ok(vec![0.0; v.elem_count()]),
        })
        .collect()
}

/// Scales `grads` so that their global L2 norm is at most `max_norm`, as
/// `torch.nn.utils.clip_grad_norm_`: coefficient `min(1, max_norm / (norm + 1e-6))`. Returns
/// the norm before clipping.
pub fn clip_grad_norm(grads: &mut [Vec<f32>], max_norm: f64) -> f64 {
    let total = grads
        .iter()
        .flat_map(|g| g.iter())
        .map(|&x| f64::from(x) * f64::from(x))
        .sum::<f64>()
        .sqrt();
    let coef = (max_norm / (total + 1e-6)).min(1.0) as f32;
    if coef < 1.0 {
        grads
            .iter_mut()
            .flat_map(|g| g.iter_mut())
            .for_each(|x| *x *= coef);
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Device;

    #[test]
    fn adam_first_step_moves_by_lr() -> Result<()> {
        // After one step, m̂ = g and v̂ = g², so each parameter moves by lr·g/(|g|+eps).
        let v = Var::from_vec(vec![1.0f32, -2.0, 3.0], 3, &Device::Cpu)?;
        let mut adam = Adam::new(&[3], 0.1, 0.9, 0.999, 1e-8);
        adam.step(std::slice::from_ref(&v), &[vec![0.5, -4.0, 0.0]])?;
        let p = v.as_tensor().to_vec1::<f32>()?;
        assert!((p[0] - 0.9).abs() < 1e-5, "{p:?}");
        assert!((p[1] + 1.9).abs() < 1e-5, "{p:?}");
        assert_eq!(p[2], 3.0);
        Ok(())
    }

    #[test]
    fn clipping_bounds_the_global_norm() {
        let mut g = vec![vec![3.0f32], vec![4.0f32]];
        let n = clip_grad_norm(&mut g, 0.5);
        assert!((n - 5.0).abs() < 1e-12);
        let after = (g[0][0].powi(2) + g[1][0].powi(2)).sqrt();
        assert!((after - 0.5).abs() < 1e-5);
        let mut small = vec![vec![0.1f32]];
        clip_grad_norm(&mut small, 0.5);
        assert_eq!(small[0][0], 0.1);
    }
}
