//! What the trainer reports after each rollout ([`RolloutLog`], [`Timing`], [`TrainResult`]),
//! and the callbacks [`Ppo::learn`] hands the log to: progress, CSV logs, checkpoints, stopping.

use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::ppo::Ppo;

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
    /// Mean of each [`EpisodeInfo::extra`](crate::EpisodeInfo::extra) key over those episodes,
    /// in first-seen order.
    pub extra: Vec<(String, f64)>,
    /// The update's losses and statistics (flattened: serialised as fields of the log).
    #[serde(flatten)]
    pub update: UpdateStats,
    /// Gradient epochs done so far (SB3's `n_updates`).
    pub n_updates: u64,
}

/// The update's part of a [`RolloutLog`], as [`Ppo::update`] returns it.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct UpdateStats {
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
    /// Whether `target_kl` stopped the update early.
    pub early_stopped: bool,
}

/// Where wall time went, in seconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    /// In [`VecEnv::step`](crate::VecEnv::step) / [`VecEnv::reset`](crate::VecEnv::reset) (the
    /// simulators).
    pub env_s: f64,
    /// Policy forward passes and bookkeeping during rollouts.
    pub rollout_policy_s: f64,
    /// Gradient updates (learning).
    pub update_s: f64,
    /// Whole of `learn`, callbacks included.
    pub total_s: f64,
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
