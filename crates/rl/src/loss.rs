//! The PPO loss of one minibatch (SB3's `PPO.train`), the per-minibatch advantage
//! normalisation, and the explained variance logged after each update.

use candle_core::Tensor;

use crate::error::Result;

/// `(A − mean(A)) / (std(A) + 1e-8)` with the unbiased std, in place; a no-op for fewer than
/// two samples (SB3 skips size-1 minibatches).
pub fn normalize_advantages(adv: &mut [f32]) {
    let n = adv.len();
    if n < 2 {
        return;
    }
    let mean = adv.iter().map(|&a| f64::from(a)).sum::<f64>() / n as f64;
    let var = adv
        .iter()
        .map(|&a| (f64::from(a) - mean).powi(2))
        .sum::<f64>()
        / (n - 1) as f64;
    let denom = var.sqrt() + 1e-8;
    adv.iter_mut()
        .for_each(|a| *a = ((f64::from(*a) - mean) / denom) as f32);
}

/// The PPO loss of one minibatch and its logged terms.
#[derive(Debug, Clone)]
pub struct LossTerms {
    /// `policy_loss − ent_coef·entropy + vf_coef·value_loss` (differentiable).
    pub loss: Tensor,
    /// Clipped surrogate loss `−mean(min(r·A, clip(r, 1−ε, 1+ε)·A))`.
    pub policy_loss: f64,
    /// `mean((R − V)²)`.
    pub value_loss: f64,
    /// Mean entropy of the policy.
    pub entropy: f64,
    /// `mean((e^{log r} − 1) − log r)`.
    pub approx_kl: f64,
    /// Fraction of samples with `|r − 1| > ε`.
    pub clip_fraction: f64,
}

/// SB3's PPO loss from `[B]` tensors of new log-probs, old log-probs, (normalised)
/// advantages, predicted values and returns, and the entropy (scalar or `[B]`).
#[allow(clippy::too_many_arguments)]
pub fn ppo_loss(
    log_prob: &Tensor,
    old_log_prob: &Tensor,
    advantages: &Tensor,
    values: &Tensor,
    returns: &Tensor,
    entropy: &Tensor,
    clip_range: f64,
    ent_coef: f64,
    vf_coef: f64,
) -> Result<LossTerms> {
    let log_ratio = log_prob.sub(old_log_prob)?;
    let ratio = log_ratio.exp()?;
    let surr1 = ratio.mul(advantages)?;
    let surr2 = ratio
        .clamp(1.0 - clip_range as f32, 1.0 + clip_range as f32)?
        .mul(advantages)?;
    let policy_loss = surr1.minimum(&surr2)?.mean_all()?.neg()?;
    let value_loss = returns.sub(values)?.sqr()?.mean_all()?;
    let entropy = entropy.mean_all()?;
    let loss = policy_loss
        .sub(&entropy.affine(ent_coef, 0.0)?)?
        .add(&value_loss.affine(vf_coef, 0.0)?)?;
    let lr: Vec<f32> = log_ratio.detach().to_vec1()?;
    let n = lr.len().max(1) as f64;
    let approx_kl = lr
        .iter()
        .map(|&x| {
            let x = f64::from(x);
            (x.exp() - 1.0) - x
        })
        .sum::<f64>()
        / n;
    let clip_fraction = lr
        .iter()
        .filter(|&&x| (f64::from(x.exp()) - 1.0).abs() > clip_range)
        .count() as f64
        / n;
    Ok(LossTerms {
        policy_loss: f64::from(policy_loss.to_scalar::<f32>()?),
        value_loss: f64::from(value_loss.to_scalar::<f32>()?),
        entropy: f64::from(entropy.to_scalar::<f32>()?),
        loss,
        approx_kl,
        clip_fraction,
    })
}

/// `1 − Var(y_true − y_pred) / Var(y_true)` (NaN if `y_true` is constant), SB3's
/// `explained_variance`.
pub fn explained_variance(y_pred: &[f32], y_true: &[f32]) -> f64 {
    let var = |xs: &mut dyn Iterator<Item = f64>| {
        let v: Vec<f64> = xs.collect();
        let m = v.iter().sum::<f64>() / v.len().max(1) as f64;
        v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len().max(1) as f64
    };
    let var_y = var(&mut y_true.iter().map(|&x| f64::from(x)));
    if var_y == 0.0 {
        return f64::NAN;
    }
    let var_d = var(&mut y_true
        .iter()
        .zip(y_pred)
        .map(|(&t, &p)| f64::from(t) - f64::from(p)));
    1.0 - var_d / var_y
}
