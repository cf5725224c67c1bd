//! Running observation and reward normalisation with the semantics of SB3's `VecNormalize`
//! (`vec_normalize.py`, `running_mean_std.py`).
//!
//! * Observations: `clip((obs − mean) / sqrt(var + eps), −clip_obs, clip_obs)` with running
//!   statistics updated (training only) with every batch of observations the envs return,
//!   including the first observations after a reset. Statistics are in `f64` like numpy's.
//! * Rewards: `clip(r / sqrt(var_R + eps), −clip_reward, clip_reward)` where `var_R` is the
//!   running variance of the per-env discounted return `R ← R·γ^dt + r` (reset to 0 when the
//!   episode ends). The mean is not subtracted. `dt` is the transition's own discount exponent;
//!   this only sets a scale.
//!
//! Observation statistics are part of a saved policy and are frozen at evaluation.

use serde::{Deserialize, Serialize};

/// Running mean and (population) variance, merged batch by batch (Chan et al.'s parallel
/// algorithm), initialised to mean 0, var 1, count 1e-4 like SB3's `RunningMeanStd`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunningMeanStd {
    /// Per-dimension mean.
    pub mean: Vec<f64>,
    /// Per-dimension population variance.
    pub var: Vec<f64>,
    /// Number of samples seen (plus the initial 1e-4).
    pub count: f64,
}

impl RunningMeanStd {
    /// Fresh statistics of `dim` dimensions.
    pub fn new(dim: usize) -> Self {
        Self {
            mean: vec![0.0; dim],
            var: vec![1.0; dim],
            count: 1e-4,
        }
    }

    /// Number of dimensions.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Merges a batch of `rows.len() / dim` samples, row-major.
    pub fn update(&mut self, rows: &[f32]) {
        let dim = self.dim();
        if dim == 0 || rows.is_empty() {
            return;
        }
        let n = rows.len() / dim;
        let mut mean = vec![0.0f64; dim];
        for row in rows.chunks_exact(dim) {
            for (m, &x) in mean.iter_mut().zip(row) {
                *m += f64::from(x);
            }
        }
        mean.iter_mut().for_each(|m| *m /= n as f64);
        let mut var = vec![0.0f64; dim];
        for row in rows.chunks_exact(dim) {
            for ((v, &x), m) in var.iter_mut().zip(row).zip(&mean) {
                let d = f64::from(x) - m;
                *v += d * d;
            }
        }
        var.iter_mut().for_each(|v| *v /= n as f64);
        self.update_from_moments(&mean, &var, n as f64);
    }

    /// Merges a batch given by its mean, population variance and count.
    pub fn update_from_moments(&mut self, batch_mean: &[f64], batch_var: &[f64], batch_count: f64) {
        let tot = self.count + batch_count;
        for i in 0..self.dim() {
            let delta = batch_mean[i] - self.mean[i];
            let new_mean = self.mean[i] + delta * batch_count / tot;
            let m_a = self.var[i] * self.count;
            let m_b = batch_var[i] * batch_count;
            let m2 = m_a + m_b + delta * delta * self.count * batch_count / tot;
            self.mean[i] = new_mean;
            self.var[i] = m2 / tot;
        }
        self.count = tot;
    }
}

/// Observation normaliser: running statistics plus the clip and epsilon.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObsNormalizer {
    /// The running statistics.
    pub rms: RunningMeanStd,
    /// Normalised observations are clipped to `[-clip, clip]` (SB3: 10).
    pub clip: f64,
    /// Added to the variance (SB3: 1e-8).
    pub epsilon: f64,
}

impl ObsNormalizer {
    /// Fresh normaliser for `dim`-sized observations.
    pub fn new(dim: usize, clip: f64, epsilon: f64) -> Self {
        Self {
            rms: RunningMeanStd::new(dim),
            clip,
            epsilon,
        }
    }

    /// Normalises `rows` (row-major, any number of rows) into a new vector.
    pub fn normalize(&self, rows: &[f32]) -> Vec<f32> {
        let dim = self.rms.dim();
        let mut out = Vec::with_capacity(rows.len());
        for row in rows.chunks_exact(dim) {
            for ((&x, m), v) in row.iter().zip(&self.rms.mean).zip(&self.rms.var) {
                let z = (f64::from(x) - m) / (v + self.epsilon).sqrt();
                out.push(z.clamp(-self.clip, self.clip) as f32);
            }
        }
        out
    }
}

/// Reward scaling by the running standard deviation of the discounted return.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RewardNormalizer {
    /// Statistics of the discounted return (one dimension).
    pub rms: RunningMeanStd,
    /// Per-env running discounted return (not saved semantics: reset with the envs).
    pub returns: Vec<f64>,
    /// Discount per unit of `dt`.
    pub gamma: f64,
    /// Scaled rewards are clipped to `[-clip, clip]` (SB3: 10).
    pub clip: f64,
    /// Added to the variance (SB3: 1e-8).
    pub epsilon: f64,
}

impl RewardNormalizer {
    /// Fresh normaliser for `n_envs` envs.
    pub fn new(n_envs: usize, gamma: f64, clip: f64, epsilon: f64) -> Self {
        Self {
            rms: RunningMeanStd::new(1),
            returns: vec![0.0; n_envs],
            gamma,
            clip,
            epsilon,
        }
    }

    /// Zeroes the running returns (on a reset of all envs).
    pub fn reset(&mut self, n_envs: usize) {
        self.returns = vec![0.0; n_envs];
    }

    /// Training step: updates the returns and statistics with the raw `rewards`, returns the
    /// scaled rewards, then zeroes the returns of the envs that are `done`.
    pub fn step(&mut self, rewards: &[f32], dt: &[f32], done: &[bool]) -> Vec<f32> {
        for (i, &r) in rewards.iter().enumerate() {
            self.returns[i] = self.returns[i] * self.gamma.powf(f64::from(dt[i])) + f64::from(r);
        }
        let n = self.returns.len() as f64;
        let mean = self.returns.iter().sum::<f64>() / n;
        let var = self.returns.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
        self.rms.update_from_moments(&[mean], &[var], n);
        let scale = (self.rms.var[0] + self.epsilon).sqrt();
        let out = rewards
            .iter()
            .map(|&r| (f64::from(r) / scale).clamp(-self.clip, self.clip) as f32)
            .collect();
        for (ret, &d) in self.returns.iter_mut().zip(done) {
            if d {
                *ret = 0.0;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn running_stats_match_the_whole_sample() {
        let data: Vec<f32> = (0..40)
            .map(|i| (i as f32 * 0.37).sin() * 5.0 + 2.0)
            .collect();
        let mut rms = RunningMeanStd::new(2);
        for chunk in data.chunks(6) {
            rms.update(chunk);
        }
        for d in 0..2 {
            let xs: Vec<f64> = data.iter().skip(d).step_by(2).map(|&x| x as f64).collect();
            let m = xs.iter().sum::<f64>() / xs.len() as f64;
            let v = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / xs.len() as f64;
            // The 1e-4 prior count shifts the result very slightly.
            assert!((rms.mean[d] - m).abs() < 1e-4, "{} vs {m}", rms.mean[d]);
            assert!(
                (rms.var[d] - v).abs() < 1e-3 * v.max(1.0),
                "{} vs {v}",
                rms.var[d]
            );
        }
    }
}
