//! # greentime-rl
//!
//! A generic PPO library with Stable-Baselines3's semantics, on candle (CPU). It knows nothing
//! of traffic: an environment implements [`Env`], and [`Ppo`] trains a Gaussian actor-critic on
//! it. Read top to bottom like CleanRL's single-file PPO:
//!
//! 1. [`env`](mod@env): the [`Env`] trait and [`VecEnv`], N envs stepped in parallel with auto-reset and
//!    per-episode seeds; truncated episodes keep their terminal observation for bootstrapping.
//! 2. [`config`]: [`PpoConfig`], the hyperparameters (the study's as defaults).
//! 3. [`normalize`]: `VecNormalize`-style observation and reward normalisation.
//! 4. [`policy`]: the actor-critic (separate tanh MLPs, orthogonal init in [`init`],
//!    state-independent log-std, the Gaussian in [`gaussian`]), inference on plain tensors, and
//!    the deployable [`Policy`].
//! 5. [`ops`]: fast tanh layers as candle custom ops (candle's CPU tanh is scalar).
//! 6. [`optim`]: Adam (no weight decay) and global-norm clipping.
//! 7. [`rollout`]: the rollout buffer, the rollout loop (unclipped Gaussian samples, truncation
//!    bootstrap) and GAE with per-step discount `γ^dt`.
//! 8. [`loss`]: SB3's clipped PPO loss, advantage normalisation, explained variance.
//! 9. [`ppo`]: the trainer, [`Ppo`]: set-up, `learn` (rollout, update, callbacks), the update.
//! 10. [`callbacks`]: the per-rollout log and timings, and the callbacks that receive them.
//! 11. [`checkpoint`]: safetensors weights + JSON manifest, checked on load; Adam moments saved
//!     for resuming.
//!
//! Determinism: parameter initialisation, action sampling and minibatch shuffling use seeded
//! ChaCha8 streams (candle's own RNG cannot be seeded); env resets are seeded per env and
//! episode. The same seed and number of envs give the same logs.
//!
//! Threads: candle 0.11's CPU matrix products use as many threads as `RAYON_NUM_THREADS` says
//! (read at each product), and its element-wise ops run on a spinning "barrier pool" sized
//! once from `CANDLE_NUM_THREADS`, else `RAYON_NUM_THREADS`, else one per physical core.
//! PPO's matrices are small: one thread is as fast, and extra candle threads spin against the
//! simulators and slow training down (`docs/ppo.md`, "Speed").
//! A program should call [`set_candle_threads`]`(1)` first thing in `main` (or export
//! `RAYON_NUM_THREADS=1`). The thread count did not change results where checked (the toy
//! task's logs are identical with 1 and 2 threads).

#![warn(missing_docs)]

pub mod callbacks;
pub mod checkpoint;
pub mod config;
pub mod env;
mod error;
pub mod gaussian;
pub mod imitation;
pub mod init;
pub mod loss;
pub mod normalize;
pub mod ops;
pub mod optim;
pub mod policy;
pub mod ppo;
pub mod rollout;

pub use callbacks::{
    Both, Callback, CheckpointEvery, Control, NoCallback, RolloutLog, Timing, TrainResult,
    UpdateStats,
};
pub use checkpoint::{Manifest, latest_checkpoint, read_manifest};
pub use config::PpoConfig;
pub use env::{Env, EnvStep, EpisodeInfo, Transition, VecEnv, VecStep, episode_seed};
pub use error::{Result, RlError};
pub use imitation::ImitationConfig;
pub use normalize::{ObsNormalizer, RewardNormalizer, RunningMeanStd};
pub use ops::TanhImpl;
pub use policy::{ActorCritic, NetLayout, Policy, PolicyNet};
pub use ppo::{Ppo, evaluate};
pub use rollout::RolloutBuffer;

/// Sets `RAYON_NUM_THREADS`, which candle reads to choose its matrix-product threads (and
/// rayon's global pool, if it is not built yet), unless it is already set.
///
/// # Safety
///
/// Changes the process environment: call it before any other thread is started (first thing
/// in `main`), as [`std::env::set_var`] requires.
pub unsafe fn set_candle_threads(n: usize) {
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        // SAFETY: the caller guarantees no other thread runs yet.
        unsafe { std::env::set_var("RAYON_NUM_THREADS", n.max(1).to_string()) };
    }
}
