//! The diagonal Gaussian with a state-independent `log_std` (SB3's
//! `DiagGaussianDistribution`): log-density and entropy, on tensors for the update.

use candle_core::Tensor;

use crate::error::Result;

/// `0.5 · ln(2π)`.
pub const HALF_LN_2PI: f64 = 0.918_938_533_204_672_8;

/// Log-density of `actions` (`[B, A]`) under `N(mean, exp(log_std)²)`, summed over the action
/// dimensions: `[B]`.
pub fn gaussian_log_prob(actions: &Tensor, mean: &Tensor, log_std: &Tensor) -> Result<Tensor> {
    let z = actions.sub(mean)?.broadcast_div(&log_std.exp()?)?;
    let lp = z
        .sqr()?
        .affine(-0.5, -HALF_LN_2PI)?
        .broadcast_sub(log_std)?;
    Ok(lp.sum(1)?)
}

/// Entropy of the diagonal Gaussian, summed over action dimensions (scalar tensor; it does
/// not depend on the state).
pub fn gaussian_entropy(log_std: &Tensor) -> Result<Tensor> {
    Ok(log_std.affine(1.0, 0.5 + HALF_LN_2PI)?.sum_all()?)
}
