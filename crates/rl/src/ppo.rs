//! PPO with Stable-Baselines3's semantics (`ppo.py`, `on_policy_algorithm.py`,
//! `buffers.py`), written out in one place. Where SB3 and CleanRL differ, this is SB3:
//!
//! | step | what this file does (SB3) |
//! |---|---|
//! | rollout | `n_steps` steps of each of the `n_envs` envs; the policy samples an **unclipped** Gaussian action, the buffer stores it and its log-prob, the env gets it clipped to `[-1, 1]` |
//! | truncation | an episode cut by a time limit (truncated and not terminated) adds `γ^dt · V(terminal_obs)` to its last reward and is then treated as done; a terminated one is not bootstrapped |
//! | GAE | `δ_t = r_t + γ^{dt_t} V_{t+1} (1−done_t) − V_t`, `A_t = δ_t + γ^{dt_t} λ (1−done_t) A_{t+1}`, bootstrapped from `V(last obs)` at the end of the rollout; returns `= A + V` |
//! | λ per decision | with variable `dt`, γ is compounded over the decision's duration (`γ^dt`) but λ is applied once per decision, not `λ^dt`: λ weighs n-step estimates by the number of decisions, which is what trades variance against bias here |
//! | minibatches | each epoch, a fresh random permutation of the `n_steps·n_envs` samples cut into `batch_size` chunks (the last may be smaller) |
//! | advantages | normalised per minibatch (`(A − mean) / (std + 1e-8)`, unbiased std), skipped for a minibatch of size 1 |
//! | loss | `−mean(min(r·A, clip(r, 1±ε)·A)) − ent_coef·entropy + vf_coef·mean((R − V)²)`: plain MSE, no 0.5, no value clipping |
//! | step | backward, global gradient norm clipped to `max_grad_norm`, Adam (no weight decay), constant learning rate |
//! | logs | means over all minibatches of the update; `approx_kl = mean((e^{log r} − 1) − log r)` over the **last epoch's** minibatches (as SB3 logs it); explained variance of the rollout's values vs returns |
//! | stop | rollouts continue while `num_timesteps < total_timesteps` |

use std::time::Instant;

use candle_core::{Device, Tensor};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::config::PpoConfig;
use crate::env::{Env, EpisodeInfo, VecEnv};
use crate::error::{Result, RlError};
use crate::normalize::{ObsNormalizer, RewardNormalizer};
use crate::optim::{Adam, clip_grad_norm, gradients};
use crate::policy::{ActorCritic, HALF_LN_2PI, NetLayout, Policy, PolicyNet};

/// Action size handled by the trainer (the [`Env`] trait has one continuous action).
pub const ACT_DIM: usize = 1;

// ---------------------------------------------------------------------------------------------
// Rollout buffer and GAE
// ---------------------------------------------------------------------------------------------

/// One rollout: `n_steps × n_envs` transitions, sample `(step, env)` at index
/// `step · n_envs + env`.
#[derive(Debug, Clone, PartialEq)]
pub struct RolloutBuffer {
    /// Steps per env.
    pub n_steps: usize,
    /// Number of envs.
    pub n_envs: usize,
    /// Observation size.
    pub obs_dim: usize,
    /// Action size.
    pub act_dim: usize,
    /// Observations the actions were taken in (normalised if normalisation is on).
    pub obs: Vec<f32>,
    /// Unclipped sampled actions.
    pub actions: Vec<f32>,
    /// Rewards (scaled if reward normalisation is on), truncation bootstraps included.
    pub rewards: Vec<f32>,
    /// Whether the observation is the first of an episode.
    pub episode_starts: Vec<bool>,
    /// `V(obs)` at collection time.
    pub values: Vec<f32>,
    /// Log-probabilities of the unclipped actions at collection time.
    pub log_probs: Vec<f32>,
    /// Discount exponents `dt` of the transitions.
    pub dts: Vec<f32>,
    /// GAE advantages (after [`Self::compute_returns_and_advantage`]).
    pub advantages: Vec<f32>,
    /// `advantages + values`, the value targets.
    pub returns: Vec<f32>,
    pos: usize,
}

impl RolloutBuffer {
    /// An empty buffer.
    pub fn new(n_steps: usize, n_envs: usize, obs_dim: usize, act_dim: usize) -> Self {
        let n = n_steps * n_envs;
        Self {
            n_steps,
            n_envs,
            obs_dim,
            act_dim,
            obs: Vec::with_capacity(n * obs_dim),
            actions: Vec::with_capacity(n * act_dim),
            rewards: Vec::with_capacity(n),
            episode_starts: Vec::with_capacity(n),
            values: Vec::with_capacity(n),
            log_probs: Vec::with_capacity(n),
            dts: Vec::with_capacity(n),
            advantages: Vec::new(),
            returns: Vec::new(),
            pos: 0,
        }
    }

    /// Empties the buffer.
    pub fn reset(&mut self) {
        self.obs.clear();
        self.actions.clear();
        self.rewards.clear();
        self.episode_starts.clear();
        self.values.clear();
        self.log_probs.clear();
        self.dts.clear();
        self.advantages.clear();
        self.returns.clear();
        self.pos = 0;
    }

    /// Number of steps stored (per env).
    pub fn pos(&self) -> usize {
        self.pos
    }

    /// Whether `n_steps` steps are stored.
    pub fn is_full(&self) -> bool {
        self.pos == self.n_steps
    }

    /// Number of samples (`pos · n_envs`).
    pub fn len(&self) -> usize {
        self.pos * self.n_envs
    }

    /// Whether the buffer is empty.
    pub fn is_empty(&self) -> bool {
        self.pos == 0
    }

    /// Appends one step of every env (each slice has one entry per env, or `obs_dim`/`act_dim`
    /// entries per env).
    #[allow(clippy::too_many_arguments)]
    pub fn add(
        &mut self,
        obs: &[f32],
        actions: &[f32],
        rewards: &[f32],
        episode_starts: &[bool],
        values: &[f32],
        log_probs: &[f32],
        dts: &[f32],
    ) -> Result<()> {
        let n = self.n_envs;
        if self.is_full()
            || obs.len() != n * self.obs_dim
            || actions.len() != n * self.act_dim
            || [
                rewards.len(),
                episode_starts.len(),
                values.len(),
                log_probs.len(),
                dts.len(),
            ]
            .iter()
            .any(|&l| l != n)
        {
            return Err(RlError::Config(
                "rollout buffer: full, or a step with the wrong number of entries".into(),
            ));
        }
        self.obs.extend_from_slice(obs);
        self.actions.extend_from_slice(actions);
        self.rewards.extend_from_slice(rewards);
        self.episode_starts.extend_from_slice(episode_starts);
        self.values.extend_from_slice(values);
        self.log_probs.extend_from_slice(log_probs);
        self.dts.extend_from_slice(dts);
        self.pos += 1;
        Ok(())
    }

    /// GAE(γ, λ) over the stored steps, SB3's `compute_returns_and_advantage` with a per-step
    /// discount `γ^dt` (see the module table). `last_values` are `V` of the observations after
    /// the last stored step and `dones` whether that last step ended each env's episode.
    pub fn compute_returns_and_advantage(
        &mut self,
        last_values: &[f32],
        dones: &[bool],
        gamma: f64,
        gae_lambda: f64,
    ) {
        let n = self.n_envs;
        let len = self.len();
        self.advantages = vec![0.0; len];
        for e in 0..n {
            let mut last_gae = 0.0f64;
            for step in (0..self.pos).rev() {
                let i = step * n + e;
                let (next_non_terminal, next_value) = if step + 1 == self.pos {
                    (f64::from(!dones[e] as u8), f64::from(last_values[e]))
                } else {
                    let j = i + n;
                    (
                        f64::from(!self.episode_starts[j] as u8),
                        f64::from(self.values[j]),
                    )
                };
                let discount = gamma.powf(f64::from(self.dts[i]));
                let delta = f64::from(self.rewards[i]) + discount * next_value * next_non_terminal
                    - f64::from(self.values[i]);
                last_gae = delta + discount * gae_lambda * next_non_terminal * last_gae;
                self.advantages[i] = last_gae as f32;
            }
        }
        self.returns = self
            .advantages
            .iter()
            .zip(&self.values)
            .map(|(a, v)| a + v)
            .collect();
    }
}

// ---------------------------------------------------------------------------------------------
// Loss
// ---------------------------------------------------------------------------------------------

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

// ---------------------------------------------------------------------------------------------
// Logs, callbacks, timing
// ---------------------------------------------------------------------------------------------

/// What the trainer reports after each rollout and update. Deterministic for a given seed
/// and number of envs (timings are kept apart, in [`Timing`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RolloutLog {
    /// 1-based rollout index (over the trainer's life, resumes included).
    pub rollout: u64,
    /// Env steps done so far (summed over envs).
    pub num_timesteps: u64,
    /// Mean raw (unscaled) reward per step in this rollout.
    pub mean_reward: f64,
    /// Episodes finished during this rollout.
    pub episodes: usize,
    /// Mean return of those episodes.
    pub ep_return_mean: Option<f64>,
    /// Mean length of those episodes.
    pub ep_len_mean: Option<f64>,
    /// Mean of each [`EpisodeInfo::extra`] key over those episodes, in first-seen order.
    pub extra: Vec<(String, f64)>,
    /// Mean clipped surrogate loss over the update's minibatches.
    pub policy_loss: f64,
    /// Mean value loss (MSE).
    pub value_loss: f64,
    /// Mean policy entropy (SB3 logs `entropy_loss = −entropy`).
    pub entropy: f64,
    /// Mean approximate KL over the last epoch's minibatches.
    pub approx_kl: f64,
    /// Mean clip fraction.
    pub clip_fraction: f64,
    /// Explained variance of the rollout's values vs returns (NaN if returns are constant).
    pub explained_variance: f64,
    /// Total loss of the last minibatch.
    pub loss: f64,
    /// Mean gradient norm before clipping.
    pub grad_norm: f64,
    /// Mean `exp(log_std)` after the update.
    pub std: f64,
    /// Gradient epochs done so far (SB3's `n_updates`).
    pub n_updates: u64,
}

/// Where wall time went, in seconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    /// In [`VecEnv::step`] / [`VecEnv::reset`] (the simulators).
    pub env_s: f64,
    /// Policy forward passes and bookkeeping during rollouts.
    pub rollout_policy_s: f64,
    /// Gradient updates (learning).
    pub update_s: f64,
    /// Whole of `learn`, callbacks included.
    pub total_s: f64,
}

/// What a callback tells the trainer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Control {
    /// Go on.
    Continue,
    /// Stop after this rollout.
    Stop,
}

/// Called by [`Ppo::learn`] after every rollout's update: progress bars, CSV logs,
/// checkpoints ([`Ppo::save`], or [`CheckpointEvery`]).
pub trait Callback {
    /// The trainer's state after the update of a rollout, and that rollout's log.
    fn on_rollout_end(&mut self, ppo: &Ppo, log: &RolloutLog) -> Result<Control>;
}

impl<F: FnMut(&Ppo, &RolloutLog) -> Result<Control>> Callback for F {
    fn on_rollout_end(&mut self, ppo: &Ppo, log: &RolloutLog) -> Result<Control> {
        self(ppo, log)
    }
}

/// A callback that does nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoCallback;

impl Callback for NoCallback {
    fn on_rollout_end(&mut self, _: &Ppo, _: &RolloutLog) -> Result<Control> {
        Ok(Control::Continue)
    }
}

/// Runs two callbacks in turn; stops if either says so.
pub struct Both<A, B>(pub A, pub B);

impl<A: Callback, B: Callback> Callback for Both<A, B> {
    fn on_rollout_end(&mut self, ppo: &Ppo, log: &RolloutLog) -> Result<Control> {
        let a = self.0.on_rollout_end(ppo, log)?;
        let b = self.1.on_rollout_end(ppo, log)?;
        Ok(if a == Control::Stop || b == Control::Stop {
            Control::Stop
        } else {
            Control::Continue
        })
    }
}

/// Saves a checkpoint to `dir/step-<num_timesteps, 12 digits>` (see
/// [`crate::checkpoint::latest_checkpoint`]) each time another `every_timesteps`
/// env steps have been done, with `metadata` in the manifest.
pub struct CheckpointEvery {
    /// Parent directory of the checkpoints.
    pub dir: std::path::PathBuf,
    /// Interval in env steps.
    pub every_timesteps: u64,
    /// Caller metadata stored in each manifest.
    pub metadata: serde_json::Value,
    next: u64,
}

impl CheckpointEvery {
    /// Checkpoints every `every_timesteps` steps under `dir`.
    pub fn new(
        dir: impl Into<std::path::PathBuf>,
        every_timesteps: u64,
        metadata: serde_json::Value,
    ) -> Self {
        Self {
            dir: dir.into(),
            every_timesteps: every_timesteps.max(1),
            metadata,
            next: every_timesteps.max(1),
        }
    }
}

impl Callback for CheckpointEvery {
    fn on_rollout_end(&mut self, ppo: &Ppo, log: &RolloutLog) -> Result<Control> {
        if log.num_timesteps >= self.next {
            let dir = self.dir.join(format!("step-{:012}", log.num_timesteps));
            ppo.save(&dir, self.metadata.clone())?;
            self.next = (log.num_timesteps / self.every_timesteps + 1) * self.every_timesteps;
        }
        Ok(Control::Continue)
    }
}

/// What [`Ppo::learn`] returns.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainResult {
    /// One log per rollout of this call.
    pub logs: Vec<RolloutLog>,
    /// Wall time of this call.
    pub timing: Timing,
    /// Env steps done in total (resumes included).
    pub num_timesteps: u64,
    /// Whether a callback stopped training before `total_timesteps`.
    pub stopped_by_callback: bool,
}

// ---------------------------------------------------------------------------------------------
// The trainer
// ---------------------------------------------------------------------------------------------

/// State of a seeded ChaCha8 stream, for checkpoints.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RngState {
    /// `seed_from_u64` seed.
    pub seed: u64,
    /// Stream number.
    pub stream: u64,
    /// Word position, as a decimal string (a `u128`).
    pub word_pos: String,
}

pub(crate) fn seeded_rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(stream);
    r
}

pub(crate) fn rng_state(r: &ChaCha8Rng, seed: u64) -> RngState {
    RngState {
        seed,
        stream: r.get_stream(),
        word_pos: r.get_word_pos().to_string(),
    }
}

pub(crate) fn rng_from_state(s: &RngState) -> Option<ChaCha8Rng> {
    let mut r = seeded_rng(s.seed, s.stream);
    r.set_word_pos(s.word_pos.parse().ok()?);
    Some(r)
}

/// The PPO trainer: actor-critic, Adam, normalisers, RNGs and counters.
pub struct Ppo {
    pub(crate) config: PpoConfig,
    pub(crate) ac: ActorCritic,
    pub(crate) adam: Adam,
    pub(crate) obs_norm: Option<ObsNormalizer>,
    pub(crate) reward_norm: Option<RewardNormalizer>,
    pub(crate) sample_rng: ChaCha8Rng,
    pub(crate) shuffle_rng: ChaCha8Rng,
    pub(crate) num_timesteps: u64,
    pub(crate) n_rollouts: u64,
    pub(crate) n_updates: u64,
    pub(crate) timing: Timing,
    buffer: RolloutBuffer,
    last_obs: Vec<f32>,
    last_episode_starts: Vec<bool>,
}

const STREAM_INIT: u64 = 0;
const STREAM_SAMPLE: u64 = 1;
const STREAM_SHUFFLE: u64 = 2;

impl Ppo {
    /// A fresh trainer for `obs_dim`-sized observations, initialised from `config.seed`.
    pub fn new(config: PpoConfig, obs_dim: usize) -> Result<Self> {
        config.validate()?;
        if obs_dim == 0 {
            return Err(RlError::Config("obs_dim must be >= 1".into()));
        }
        let layout = NetLayout {
            obs_dim,
            act_dim: ACT_DIM,
            pi_layers: config.pi_layers.clone(),
            vf_layers: config.vf_layers.clone(),
        };
        let mut init_rng = seeded_rng(config.seed, STREAM_INIT);
        let ac = ActorCritic::new(
            layout,
            config.log_std_init,
            config.ortho_init,
            config.tanh_impl,
            &mut init_rng,
        )?;
        Ok(Self::from_parts(config, ac, None))
    }

    /// A trainer starting from an existing actor-critic (e.g. weights imported from SB3, or set
    /// by hand in tests), with fresh Adam state. Its layout must match `config`'s layers and
    /// the one-dimensional action.
    pub fn with_actor_critic(config: PpoConfig, ac: ActorCritic) -> Result<Self> {
        config.validate()?;
        let l = ac.layout();
        if l.act_dim != ACT_DIM
            || l.pi_layers != config.pi_layers
            || l.vf_layers != config.vf_layers
        {
            return Err(RlError::Config(format!(
                "actor-critic layout {l:?} does not match the config's layers or the 1-D action"
            )));
        }
        Ok(Self::from_parts(config, ac, None))
    }

    pub(crate) fn from_parts(config: PpoConfig, ac: ActorCritic, adam: Option<Adam>) -> Self {
        let obs_dim = ac.layout().obs_dim;
        let sizes: Vec<usize> = ac.vars().iter().map(|v| v.elem_count()).collect();
        let adam = adam.unwrap_or_else(|| {
            Adam::new(
                &sizes,
                config.learning_rate,
                config.adam_beta1,
                config.adam_beta2,
                config.adam_eps,
            )
        });
        let obs_norm = config
            .normalize_obs
            .then(|| ObsNormalizer::new(obs_dim, config.clip_obs, config.norm_epsilon));
        let reward_norm = config.normalize_reward.then(|| {
            RewardNormalizer::new(
                config.n_envs,
                config.gamma,
                config.clip_reward,
                config.norm_epsilon,
            )
        });
        Self {
            buffer: RolloutBuffer::new(config.n_steps, config.n_envs, obs_dim, ACT_DIM),
            sample_rng: seeded_rng(config.seed, STREAM_SAMPLE),
            shuffle_rng: seeded_rng(config.seed, STREAM_SHUFFLE),
            config,
            ac,
            adam,
            obs_norm,
            reward_norm,
            num_timesteps: 0,
            n_rollouts: 0,
            n_updates: 0,
            timing: Timing::default(),
            last_obs: Vec::new(),
            last_episode_starts: Vec::new(),
        }
    }

    /// The hyperparameters.
    pub fn config(&self) -> &PpoConfig {
        &self.config
    }

    /// Changes the training budget (e.g. to continue a resumed run further).
    pub fn set_total_timesteps(&mut self, total: u64) {
        self.config.total_timesteps = total;
    }

    /// Observation size.
    pub fn obs_dim(&self) -> usize {
        self.ac.layout().obs_dim
    }

    /// Env steps done (summed over envs).
    pub fn num_timesteps(&self) -> u64 {
        self.num_timesteps
    }

    /// Rollouts done.
    pub fn n_rollouts(&self) -> u64 {
        self.n_rollouts
    }

    /// Cumulative wall-time split over the trainer's life (this process).
    pub fn timing(&self) -> Timing {
        self.timing
    }

    /// The trainable actor-critic.
    pub fn actor_critic(&self) -> &ActorCritic {
        &self.ac
    }

    /// The Adam state.
    pub fn optimizer(&self) -> &Adam {
        &self.adam
    }

    /// The last rollout (advantages and returns included).
    pub fn buffer(&self) -> &RolloutBuffer {
        &self.buffer
    }

    /// The current observation normaliser (running statistics), if enabled.
    pub fn obs_normalizer(&self) -> Option<&ObsNormalizer> {
        self.obs_norm.as_ref()
    }

    /// A frozen deployable copy of the current policy (weights and observation statistics).
    pub fn policy(&self) -> Result<Policy> {
        Policy::new(self.ac.snapshot()?, self.obs_norm.clone())
    }

    fn normalize(&self, raw: &[f32]) -> Vec<f32> {
        match &self.obs_norm {
            Some(n) => n.normalize(raw),
            None => raw.to_vec(),
        }
    }

    /// Resets every env and the normalisers' per-episode state (SB3 `_setup_learn`).
    pub fn reset_envs<E: Env>(&mut self, venv: &mut VecEnv<E>) -> Result<()> {
        self.check_venv(venv)?;
        let t = Instant::now();
        let raw = venv.reset()?;
        self.timing.env_s += t.elapsed().as_secs_f64();
        if let Some(n) = &mut self.obs_norm {
            n.rms.update(&raw);
        }
        if let Some(r) = &mut self.reward_norm {
            r.reset(venv.num_envs());
        }
        self.last_obs = self.normalize(&raw);
        self.last_episode_starts = vec![true; venv.num_envs()];
        Ok(())
    }

    fn check_venv<E: Env>(&self, venv: &VecEnv<E>) -> Result<()> {
        if venv.num_envs() != self.config.n_envs {
            return Err(RlError::Config(format!(
                "the config says n_envs = {}, the VecEnv has {}",
                self.config.n_envs,
                venv.num_envs()
            )));
        }
        if venv.obs_dim() != self.obs_dim() {
            return Err(RlError::Env(format!(
                "the envs give observations of size {}, the policy takes {}",
                venv.obs_dim(),
                self.obs_dim()
            )));
        }
        Ok(())
    }

    /// Collects one rollout of `n_steps` per env into [`Self::buffer`] and computes its
    /// advantages. Resets the envs first if [`Self::reset_envs`] has not been called. Returns
    /// the raw mean reward per step and the episodes that ended.
    pub fn collect_rollout<E: Env>(
        &mut self,
        venv: &mut VecEnv<E>,
    ) -> Result<(f64, Vec<EpisodeInfo>)> {
        self.check_venv(venv)?;
        if self.last_episode_starts.len() != venv.num_envs() {
            self.reset_envs(venv)?;
        }
        let n_envs = venv.num_envs();
        let obs_dim = self.obs_dim();
        let net: PolicyNet = self.ac.detached();
        let log_std: Vec<f32> = net.log_std().to_vec1()?;
        let std: Vec<f32> = log_std.iter().map(|l| l.exp()).collect();
        let gamma = self.config.gamma;
        let dev = Device::Cpu;
        let mut infos = Vec::new();
        let mut reward_sum = 0f64;
        self.buffer.reset();
        let mut t_env = 0f64;
        let t_all = Instant::now();
        for _ in 0..self.config.n_steps {
            let obs_t = Tensor::from_slice(&self.last_obs, (n_envs, obs_dim), &dev)?;
            let mean: Vec<f32> = net.action_mean(&obs_t)?.flatten_all()?.to_vec1()?;
            let values: Vec<f32> = net.value(&obs_t)?.to_vec1()?;
            let mut actions = Vec::with_capacity(n_envs * ACT_DIM);
            let mut log_probs = Vec::with_capacity(n_envs);
            for e in 0..n_envs {
                let mut lp = 0f64;
                for d in 0..ACT_DIM {
                    let eps: f32 = StandardNormal.sample(&mut self.sample_rng);
                    let m = mean[e * ACT_DIM + d];
                    let a = m + std[d] * eps;
                    let z = (f64::from(a) - f64::from(m)) / f64::from(std[d]);
                    lp += -0.5 * z * z - f64::from(log_std[d]) - HALF_LN_2PI;
                    actions.push(a);
                }
                log_probs.push(lp as f32);
            }
            let clipped: Vec<f32> = actions.iter().map(|a| a.clamp(-1.0, 1.0)).collect();

            let t = Instant::now();
            let step = venv.step(&clipped)?;
            t_env += t.elapsed().as_secs_f64();
            self.num_timesteps += n_envs as u64;

            if let Some(n) = &mut self.obs_norm {
                n.rms.update(&step.obs);
            }
            let new_obs = self.normalize(&step.obs);
            let raw: Vec<f32> = step.envs.iter().map(|s| s.reward).collect();
            let dts: Vec<f32> = step.envs.iter().map(|s| s.dt).collect();
            let dones: Vec<bool> = step.envs.iter().map(|s| s.done()).collect();
            reward_sum += raw.iter().map(|&r| f64::from(r)).sum::<f64>();
            let mut rewards = match &mut self.reward_norm {
                Some(r) => r.step(&raw, &dts, &dones),
                None => raw,
            };
            // Truncation: bootstrap with γ^dt · V(terminal obs) (SB3 on_policy_algorithm.py).
            let truncated: Vec<usize> = (0..n_envs).filter(|&e| step.envs[e].truncated).collect();
            if !truncated.is_empty() {
                let mut rows = Vec::with_capacity(truncated.len() * obs_dim);
                for &e in &truncated {
                    let term = step.envs[e].terminal_obs.as_deref().unwrap_or(&[]);
                    rows.extend(self.normalize(term));
                }
                let tv: Vec<f32> = net
                    .value(&Tensor::from_vec(rows, (truncated.len(), obs_dim), &dev)?)?
                    .to_vec1()?;
                for (k, &e) in truncated.iter().enumerate() {
                    let discount = gamma.powf(f64::from(dts[e]));
                    rewards[e] = (f64::from(rewards[e]) + discount * f64::from(tv[k])) as f32;
                }
            }
            infos.extend(step.envs.into_iter().filter_map(|s| s.info));
            self.buffer.add(
                &self.last_obs,
                &actions,
                &rewards,
                &self.last_episode_starts,
                &values,
                &log_probs,
                &dts,
            )?;
            self.last_obs = new_obs;
            self.last_episode_starts = dones;
        }
        let obs_t = Tensor::from_slice(&self.last_obs, (n_envs, obs_dim), &dev)?;
        let last_values: Vec<f32> = net.value(&obs_t)?.to_vec1()?;
        self.buffer.compute_returns_and_advantage(
            &last_values,
            &self.last_episode_starts,
            gamma,
            self.config.gae_lambda,
        );
        self.timing.env_s += t_env;
        self.timing.rollout_policy_s += t_all.elapsed().as_secs_f64() - t_env;
        let mean_reward = reward_sum / self.buffer.len().max(1) as f64;
        Ok((mean_reward, infos))
    }

    /// `n_epochs` passes of minibatch updates over the current rollout. Returns the update's
    /// part of the log (policy/value loss, entropy, KL, clip fraction, explained variance,
    /// last loss, mean gradient norm).
    pub fn update(&mut self) -> Result<UpdateStats> {
        let t0 = Instant::now();
        let cfg = &self.config;
        let n = self.buffer.len();
        let obs_dim = self.obs_dim();
        let net = self.ac.trainable();
        let dev = Device::Cpu;
        let mut stats = UpdateStats::default();
        let (mut pg, mut vf, mut ent, mut cf, mut gn) = (vec![], vec![], vec![], vec![], vec![]);
        let mut kls = vec![];
        let mut indices: Vec<usize> = (0..n).collect();
        let mut continue_training = true;
        for _epoch in 0..cfg.n_epochs {
            kls.clear();
            indices.shuffle(&mut self.shuffle_rng);
            for chunk in indices.chunks(cfg.batch_size) {
                let b = chunk.len();
                let mut obs = Vec::with_capacity(b * obs_dim);
                let mut act = Vec::with_capacity(b * ACT_DIM);
                let (mut old_lp, mut adv, mut ret) = (
                    Vec::with_capacity(b),
                    Vec::with_capacity(b),
                    Vec::with_capacity(b),
                );
                for &i in chunk {
                    obs.extend_from_slice(&self.buffer.obs[i * obs_dim..(i + 1) * obs_dim]);
                    act.extend_from_slice(&self.buffer.actions[i * ACT_DIM..(i + 1) * ACT_DIM]);
                    old_lp.push(self.buffer.log_probs[i]);
                    adv.push(self.buffer.advantages[i]);
                    ret.push(self.buffer.returns[i]);
                }
                if cfg.normalize_advantage {
                    normalize_advantages(&mut adv);
                }
                let obs = Tensor::from_vec(obs, (b, obs_dim), &dev)?;
                let act = Tensor::from_vec(act, (b, ACT_DIM), &dev)?;
                let old_lp = Tensor::from_vec(old_lp, b, &dev)?;
                let adv = Tensor::from_vec(adv, b, &dev)?;
                let ret = Tensor::from_vec(ret, b, &dev)?;
                let (log_prob, values, entropy) = net.evaluate_actions(&obs, &act)?;
                let terms = ppo_loss(
                    &log_prob,
                    &old_lp,
                    &adv,
                    &values,
                    &ret,
                    &entropy,
                    cfg.clip_range,
                    cfg.ent_coef,
                    cfg.vf_coef,
                )?;
                pg.push(terms.policy_loss);
                vf.push(terms.value_loss);
                ent.push(terms.entropy);
                cf.push(terms.clip_fraction);
                kls.push(terms.approx_kl);
                if cfg
                    .target_kl
                    .is_some_and(|target| terms.approx_kl > 1.5 * target)
                {
                    continue_training = false;
                    break;
                }
                let mut grads = gradients(&terms.loss, self.ac.vars())?;
                gn.push(clip_grad_norm(&mut grads, cfg.max_grad_norm));
                self.adam.step(self.ac.vars(), &grads)?;
                stats.loss = f64::from(terms.loss.to_scalar::<f32>()?);
            }
            self.n_updates += 1;
            if !continue_training {
                break;
            }
        }
        let mean = |v: &[f64]| {
            if v.is_empty() {
                f64::NAN
            } else {
                v.iter().sum::<f64>() / v.len() as f64
            }
        };
        stats.policy_loss = mean(&pg);
        stats.value_loss = mean(&vf);
        stats.entropy = mean(&ent);
        stats.clip_fraction = mean(&cf);
        stats.approx_kl = mean(&kls);
        stats.grad_norm = mean(&gn);
        stats.explained_variance = explained_variance(&self.buffer.values, &self.buffer.returns);
        let log_std: Vec<f32> = self.ac.detached().log_std().to_vec1()?;
        stats.std = log_std.iter().map(|l| f64::from(l.exp())).sum::<f64>() / log_std.len() as f64;
        stats.early_stopped = !continue_training;
        self.timing.update_s += t0.elapsed().as_secs_f64();
        Ok(stats)
    }

    /// Trains until `total_timesteps` (SB3 `learn`): resets the envs, then alternates
    /// [`Self::collect_rollout`] and [`Self::update`], calling `callback` after each update.
    pub fn learn<E: Env>(
        &mut self,
        venv: &mut VecEnv<E>,
        callback: &mut dyn Callback,
    ) -> Result<TrainResult> {
        let before = self.timing;
        let t0 = Instant::now();
        self.reset_envs(venv)?;
        let mut logs = Vec::new();
        let mut stopped = false;
        while self.num_timesteps < self.config.total_timesteps {
            let (mean_reward, infos) = self.collect_rollout(venv)?;
            self.n_rollouts += 1;
            let u = self.update()?;
            let log = self.make_log(mean_reward, &infos, &u);
            let control = callback.on_rollout_end(self, &log)?;
            logs.push(log);
            if control == Control::Stop {
                stopped = true;
                break;
            }
        }
        let timing = Timing {
            env_s: self.timing.env_s - before.env_s,
            rollout_policy_s: self.timing.rollout_policy_s - before.rollout_policy_s,
            update_s: self.timing.update_s - before.update_s,
            total_s: t0.elapsed().as_secs_f64(),
        };
        self.timing.total_s += timing.total_s;
        Ok(TrainResult {
            logs,
            timing,
            num_timesteps: self.num_timesteps,
            stopped_by_callback: stopped,
        })
    }

    fn make_log(&self, mean_reward: f64, infos: &[EpisodeInfo], u: &UpdateStats) -> RolloutLog {
        let n = infos.len();
        let avg = |f: &dyn Fn(&EpisodeInfo) -> f64| {
            (n > 0).then(|| infos.iter().map(f).sum::<f64>() / n as f64)
        };
        let mut keys: Vec<(String, f64, usize)> = Vec::new();
        for info in infos {
            for (k, v) in &info.extra {
                match keys.iter_mut().find(|(kk, _, _)| kk == k) {
                    Some(e) => {
                        e.1 += v;
                        e.2 += 1;
                    }
                    None => keys.push((k.clone(), *v, 1)),
                }
            }
        }
        RolloutLog {
            rollout: self.n_rollouts,
            num_timesteps: self.num_timesteps,
            mean_reward,
            episodes: n,
            ep_return_mean: avg(&|i| i.episode_return),
            ep_len_mean: avg(&|i| i.length as f64),
            extra: keys
                .into_iter()
                .map(|(k, s, c)| (k, s / c as f64))
                .collect(),
            policy_loss: u.policy_loss,
            value_loss: u.value_loss,
            entropy: u.entropy,
            approx_kl: u.approx_kl,
            clip_fraction: u.clip_fraction,
            explained_variance: u.explained_variance,
            loss: u.loss,
            grad_norm: u.grad_norm,
            std: u.std,
            n_updates: self.n_updates,
        }
    }
}

/// The update's part of a [`RolloutLog`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct UpdateStats {
    /// Mean clipped surrogate loss.
    pub policy_loss: f64,
    /// Mean value loss.
    pub value_loss: f64,
    /// Mean entropy.
    pub entropy: f64,
    /// Mean approximate KL of the last epoch.
    pub approx_kl: f64,
    /// Mean clip fraction.
    pub clip_fraction: f64,
    /// Explained variance of the rollout.
    pub explained_variance: f64,
    /// Loss of the last minibatch.
    pub loss: f64,
    /// Mean pre-clip gradient norm.
    pub grad_norm: f64,
    /// Mean `exp(log_std)` after the update.
    pub std: f64,
    /// Whether `target_kl` stopped the update early.
    pub early_stopped: bool,
}

/// Runs `policy` deterministically (mean action, clipped) for one episode per seed, each at
/// most `max_steps` steps. Returns the episodes' summaries (the env's own [`EpisodeInfo`] if it
/// gives one, else the counted return and length).
pub fn evaluate<E: Env>(
    policy: &Policy,
    env: &mut E,
    seeds: &[u64],
    max_steps: usize,
) -> Result<Vec<EpisodeInfo>> {
    let mut out = Vec::with_capacity(seeds.len());
    for &seed in seeds {
        let mut obs = env.reset(seed);
        let (mut ret, mut len) = (0f64, 0usize);
        let mut info = None;
        while len < max_steps {
            let a = policy.act_deterministic(&obs)?;
            let t = env.step(a[0]);
            ret += f64::from(t.reward);
            len += 1;
            if t.done() {
                info = t.info;
                break;
            }
            obs = t.obs;
        }
        out.push(info.unwrap_or(EpisodeInfo {
            episode_return: ret,
            length: len,
            extra: Vec::new(),
        }));
    }
    Ok(out)
}
