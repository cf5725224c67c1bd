//! The PPO trainer, with Stable-Baselines3's semantics (`ppo.py`, `on_policy_algorithm.py`,
//! `buffers.py`): [`Ppo::learn`] alternates [`Ppo::collect_rollout`] (in [`crate::rollout`])
//! and [`Ppo::update`] (the loss in [`crate::loss`]), and reports to the callbacks of
//! [`crate::callbacks`]. Where SB3 and CleanRL differ, this is SB3:
//!
//! | step | what the trainer does (SB3) |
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

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::callbacks::{Callback, Control, RolloutLog, Timing, TrainResult, UpdateStats};
use crate::config::PpoConfig;
use crate::env::{Env, EpisodeInfo, VecEnv};
use crate::error::{Result, RlError};
use crate::loss::{explained_variance, ppo_loss};
use crate::normalize::{ObsNormalizer, RewardNormalizer};
use crate::optim::{Adam, clip_grad_norm, gradients};
use crate::policy::{ActorCritic, NetLayout, Policy};
use crate::rollout::RolloutBuffer;

/// Action size handled by the trainer (the [`Env`] trait has one continuous action).
pub const ACT_DIM: usize = 1;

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
    pub(crate) buffer: RolloutBuffer,
    /// The envs' current observations (normalised), the next rollout's first.
    pub(crate) last_obs: Vec<f32>,
    /// Whether each env's current observation starts an episode.
    pub(crate) last_episode_starts: Vec<bool>,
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
            let update = self.update()?;
            let log = self.make_log(mean_reward, &infos, update);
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

    /// `n_epochs` passes of minibatch updates over the current rollout. Returns the update's
    /// part of the log (policy/value loss, entropy, KL, clip fraction, explained variance,
    /// last loss, mean gradient norm).
    pub fn update(&mut self) -> Result<UpdateStats> {
        let t0 = Instant::now();
        let cfg = &self.config;
        let n = self.buffer.len();
        let net = self.ac.trainable();
        let mut stats = UpdateStats::default();
        let (mut pg, mut vf, mut ent, mut cf, mut gn) = (vec![], vec![], vec![], vec![], vec![]);
        let mut kls = vec![];
        let mut indices: Vec<usize> = (0..n).collect();
        let mut continue_training = true;
        for _epoch in 0..cfg.n_epochs {
            kls.clear();
            indices.shuffle(&mut self.shuffle_rng);
            for chunk in indices.chunks(cfg.batch_size) {
                let mb = self.buffer.minibatch(chunk, cfg.normalize_advantage)?;
                let (log_prob, values, entropy) = net.evaluate_actions(&mb.obs, &mb.actions)?;
                let terms = ppo_loss(
                    &log_prob,
                    &mb.old_log_prob,
                    &mb.advantages,
                    &values,
                    &mb.returns,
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
    fn make_log(&self, mean_reward: f64, infos: &[EpisodeInfo], update: UpdateStats) -> RolloutLog {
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
            update,
            n_updates: self.n_updates,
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
}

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::Transition;

    /// Observations that vary with the seed and the step; reward −action².
    struct Wobble {
        seed: u64,
        t: u32,
    }

    impl Wobble {
        fn obs(&self) -> Vec<f32> {
            let x = (self.seed % 97) as f32 * 0.01 + self.t as f32 * 0.1;
            vec![x.sin(), x.cos(), (0.3 * x).sin()]
        }
    }

    impl Env for Wobble {
        fn obs_dim(&self) -> usize {
            3
        }
        fn reset(&mut self, seed: u64) -> Vec<f32> {
            (self.seed, self.t) = (seed, 0);
            self.obs()
        }
        fn step(&mut self, action: f32) -> Transition {
            self.t += 1;
            let mut tr = Transition::new(self.obs(), -action * action);
            tr.truncated = self.t == 10;
            tr
        }
    }

    /// The rollout's log-probs (`rollout::gaussian_log_prob_host`, f64) and the update's
    /// ([`crate::gaussian::gaussian_log_prob`], f32 tensors) are separate code: before the first
    /// gradient step they must agree, so the first minibatch's PPO ratio is 1 — up to f32
    /// rounding, as they round differently (exactly 1 for 20 of the 32 samples here, within
    /// 5e-7 for the others).
    #[test]
    fn first_minibatch_ratio() {
        let config = PpoConfig {
            n_envs: 2,
            n_steps: 64,
            batch_size: 32,
            seed: 5,
            ..PpoConfig::default()
        };
        let mut ppo = Ppo::new(config.clone(), 3).unwrap();
        let envs = (0..2).map(|_| Wobble { seed: 0, t: 0 }).collect();
        let mut venv = VecEnv::new(envs, 5).unwrap();
        ppo.collect_rollout(&mut venv).unwrap();
        // the update's first minibatch: the same permutation, from the same stream state
        let mut indices: Vec<usize> = (0..ppo.buffer.len()).collect();
        indices.shuffle(&mut ppo.shuffle_rng.clone());
        let mb = ppo
            .buffer
            .minibatch(&indices[..config.batch_size], config.normalize_advantage)
            .unwrap();
        let net = ppo.ac.trainable();
        let (log_prob, _, _) = net.evaluate_actions(&mb.obs, &mb.actions).unwrap();
        let ratio: Vec<f32> = log_prob
            .sub(&mb.old_log_prob)
            .unwrap()
            .exp()
            .unwrap()
            .to_vec1()
            .unwrap();
        assert_eq!(ratio.len(), config.batch_size);
        for r in ratio {
            assert!((r - 1.0).abs() <= 1e-6, "ratio {r}");
        }
    }
}
