//! PPO hyperparameters. The defaults are the study's (SB3 names and semantics).

use serde::{Deserialize, Serialize};

use crate::error::{Result, RlError};
use crate::ops::TanhImpl;

/// PPO hyperparameters, named as in Stable-Baselines3. `Default` gives the study's values.
///
/// Unknown fields are rejected when deserialising; missing fields take the defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PpoConfig {
    /// Adam learning rate, constant (SB3 `learning_rate=3e-4`, no annealing).
    pub learning_rate: f64,
    /// Steps collected per env per rollout (SB3 `n_steps`).
    pub n_steps: usize,
    /// Minibatch size (SB3 `batch_size`); the last minibatch of an epoch may be smaller.
    pub batch_size: usize,
    /// Passes over each rollout (SB3 `n_epochs`).
    pub n_epochs: usize,
    /// Discount per unit of [`crate::Transition::dt`] (per step when `dt = 1`).
    pub gamma: f64,
    /// GAE λ, applied once per decision whatever its `dt` (see [`crate::RolloutBuffer`]).
    pub gae_lambda: f64,
    /// Clipping range of the probability ratio (SB3 `clip_range`, constant).
    pub clip_range: f64,
    /// Entropy bonus coefficient.
    pub ent_coef: f64,
    /// Value loss coefficient (the value loss is a plain MSE, no 0.5 factor, no clipping).
    pub vf_coef: f64,
    /// Global gradient norm bound.
    pub max_grad_norm: f64,
    /// Normalise advantages per minibatch (skipped for a minibatch of size 1).
    pub normalize_advantage: bool,
    /// Stop an update early when the approximate KL exceeds `1.5 · target_kl` (SB3; `None`
    /// disables it, the default).
    pub target_kl: Option<f64>,
    /// Hidden layer sizes of the policy MLP (tanh).
    pub pi_layers: Vec<usize>,
    /// Hidden layer sizes of the value MLP (tanh), separate from the policy's.
    pub vf_layers: Vec<usize>,
    /// Initial value of the state-independent log standard deviation.
    pub log_std_init: f64,
    /// Orthogonal initialisation (gains √2 hidden, 0.01 action head, 1.0 value head; zero
    /// biases). `false` gives PyTorch's default `nn.Linear` initialisation.
    pub ortho_init: bool,
    /// Adam ε (SB3 sets 1e-5).
    pub adam_eps: f64,
    /// Adam β₁.
    pub adam_beta1: f64,
    /// Adam β₂.
    pub adam_beta2: f64,
    /// Training stops at the first rollout boundary at or past this many env steps (summed
    /// over envs), as SB3's `learn` does.
    pub total_timesteps: u64,
    /// Seed of the parameter initialisation, action sampling and minibatch shuffling.
    pub seed: u64,
    /// Number of parallel envs the trainer expects.
    pub n_envs: usize,
    /// `VecNormalize`-style running observation normalisation.
    pub normalize_obs: bool,
    /// `VecNormalize`-style reward scaling by the running std of the discounted return.
    pub normalize_reward: bool,
    /// Observation clip after normalisation.
    pub clip_obs: f64,
    /// Reward clip after scaling.
    pub clip_reward: f64,
    /// ε added to variances in normalisation.
    pub norm_epsilon: f64,
    /// How hidden layers compute `tanh(x·Wᵀ + b)` ([`TanhImpl`]; the default fused op is
    /// within 1e-6 of `tanh` and the fastest, `docs/ppo.md`). Numerics only; not a
    /// hyperparameter.
    pub tanh_impl: TanhImpl,
}

impl Default for PpoConfig {
    fn default() -> Self {
        Self {
            learning_rate: 3e-4,
            n_steps: 2048,
            batch_size: 1024,
            n_epochs: 10,
            gamma: 0.995,
            gae_lambda: 0.97,
            clip_range: 0.1,
            ent_coef: 0.01,
            vf_coef: 0.5,
            max_grad_norm: 0.5,
            normalize_advantage: true,
            target_kl: None,
            pi_layers: vec![128, 128],
            vf_layers: vec![128, 128],
            log_std_init: 0.0,
            ortho_init: true,
            adam_eps: 1e-5,
            adam_beta1: 0.9,
            adam_beta2: 0.999,
            total_timesteps: 500_000,
            seed: 0,
            n_envs: 1,
            normalize_obs: false,
            normalize_reward: false,
            clip_obs: 10.0,
            clip_reward: 10.0,
            norm_epsilon: 1e-8,
            tanh_impl: TanhImpl::Fused,
        }
    }
}

impl PpoConfig {
    /// Checks ranges and consistency.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(RlError::Config(m));
        if !(self.learning_rate > 0.0 && self.learning_rate.is_finite()) {
            return bad(format!(
                "learning_rate must be > 0, got {}",
                self.learning_rate
            ));
        }
        if !(self.log_std_init.is_finite() && (-20.0..=2.0).contains(&self.log_std_init)) {
            return bad(format!(
                "log_std_init must be a finite value in [-20, 2], got {}",
                self.log_std_init
            ));
        }
        if self.n_steps == 0 || self.batch_size == 0 || self.n_epochs == 0 || self.n_envs == 0 {
            return bad("n_steps, batch_size, n_epochs and n_envs must be >= 1".into());
        }
        if !(0.0..=1.0).contains(&self.gamma) || !(0.0..=1.0).contains(&self.gae_lambda) {
            return bad(format!(
                "gamma and gae_lambda must be in [0, 1], got {} and {}",
                self.gamma, self.gae_lambda
            ));
        }
        if self.clip_range.is_nan() || self.clip_range <= 0.0 {
            return bad(format!("clip_range must be > 0, got {}", self.clip_range));
        }
        if self.max_grad_norm.is_nan() || self.max_grad_norm <= 0.0 {
            return bad(format!(
                "max_grad_norm must be > 0, got {}",
                self.max_grad_norm
            ));
        }
        if self.pi_layers.contains(&0) || self.vf_layers.contains(&0) {
            return bad("hidden layer sizes must be >= 1".into());
        }
        if !(0.0..1.0).contains(&self.adam_beta1) || !(0.0..1.0).contains(&self.adam_beta2) {
            return bad("adam betas must be in [0, 1)".into());
        }
        if !(self.clip_obs > 0.0 && self.clip_reward > 0.0 && self.norm_epsilon >= 0.0) {
            return bad("clip_obs and clip_reward must be > 0, norm_epsilon >= 0".into());
        }
        if self.batch_size > self.n_steps * self.n_envs {
            return bad(format!(
                "batch_size {} is larger than a rollout (n_steps {} x n_envs {})",
                self.batch_size, self.n_steps, self.n_envs
            ));
        }
        Ok(())
    }
}
