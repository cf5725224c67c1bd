//! Collecting experience: the rollout buffer, the rollout loop (sampling, truncation
//! bootstrap, reward normalisation) and GAE over the collected steps.

use std::time::Instant;

use candle_core::{Device, Tensor};
use rand_distr::{Distribution, StandardNormal};

use crate::env::{Env, EpisodeInfo, VecEnv};
use crate::error::{Result, RlError};
use crate::gaussian::HALF_LN_2PI;
use crate::loss::normalize_advantages;
use crate::policy::PolicyNet;
use crate::ppo::{ACT_DIM, Ppo};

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

    /// The samples `indices` as one minibatch of `[B, ·]` tensors, advantages normalised over
    /// the minibatch if `normalize_advantage`.
    pub(crate) fn minibatch(
        &self,
        indices: &[usize],
        normalize_advantage: bool,
    ) -> Result<Minibatch> {
        let (b, obs_dim, act_dim) = (indices.len(), self.obs_dim, self.act_dim);
        let mut obs = Vec::with_capacity(b * obs_dim);
        let mut act = Vec::with_capacity(b * act_dim);
        let (mut old_lp, mut adv, mut ret) = (
            Vec::with_capacity(b),
            Vec::with_capacity(b),
            Vec::with_capacity(b),
        );
        for &i in indices {
            obs.extend_from_slice(&self.obs[i * obs_dim..(i + 1) * obs_dim]);
            act.extend_from_slice(&self.actions[i * act_dim..(i + 1) * act_dim]);
            old_lp.push(self.log_probs[i]);
            adv.push(self.advantages[i]);
            ret.push(self.returns[i]);
        }
        if normalize_advantage {
            normalize_advantages(&mut adv);
        }
        let dev = Device::Cpu;
        Ok(Minibatch {
            obs: Tensor::from_vec(obs, (b, obs_dim), &dev)?,
            actions: Tensor::from_vec(act, (b, act_dim), &dev)?,
            old_log_prob: Tensor::from_vec(old_lp, b, &dev)?,
            advantages: Tensor::from_vec(adv, b, &dev)?,
            returns: Tensor::from_vec(ret, b, &dev)?,
        })
    }
}

/// Some of a rollout's samples, as the update takes them.
pub(crate) struct Minibatch {
    /// `[B, obs_dim]`.
    pub(crate) obs: Tensor,
    /// `[B, act_dim]`, unclipped.
    pub(crate) actions: Tensor,
    /// `[B]`, at collection time.
    pub(crate) old_log_prob: Tensor,
    /// `[B]`.
    pub(crate) advantages: Tensor,
    /// `[B]`.
    pub(crate) returns: Tensor,
}

impl Ppo {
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
                let m = &mean[e * ACT_DIM..(e + 1) * ACT_DIM];
                for d in 0..ACT_DIM {
                    let eps: f32 = StandardNormal.sample(&mut self.sample_rng);
                    actions.push(m[d] + std[d] * eps);
                }
                let a = &actions[e * ACT_DIM..(e + 1) * ACT_DIM];
                log_probs.push(gaussian_log_prob_host(a, m, &std, &log_std));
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
}

/// [`gaussian_log_prob`](crate::gaussian::gaussian_log_prob) of one action, on the host: in f64,
/// rounded once, where the update's tensor version computes in f32, so the two can differ by an
/// f32 ulp or two (a PPO ratio of 1 ± 5e-7 in the first minibatch, see the test
/// `first_minibatch_ratio` in `ppo.rs`). Not unified, as either way would change the results.
fn gaussian_log_prob_host(action: &[f32], mean: &[f32], std: &[f32], log_std: &[f32]) -> f32 {
    let mut lp = 0f64;
    for d in 0..action.len() {
        let z = (f64::from(action[d]) - f64::from(mean[d])) / f64::from(std[d]);
        lp += -0.5 * z * z - f64::from(log_std[d]) - HALF_LN_2PI;
    }
    lp as f32
}
