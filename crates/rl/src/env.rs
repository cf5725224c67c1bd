//! The environment interface and the vectorised runner.
//!
//! An [`Env`] is a single-agent episodic task with a flat `f32` observation and one continuous
//! action in `[-1, 1]`. [`VecEnv`] holds `N` of them, steps them in parallel and resets each one
//! automatically when its episode ends, like Stable-Baselines3's `VecEnv`s:
//!
//! * the observation returned for an env whose episode just ended is the **first observation of
//!   its next episode**; the last observation of the finished episode is handed back separately
//!   ([`EnvStep::terminal_obs`]) so that a *truncated* episode can be bootstrapped with
//!   `γ^dt · V(terminal_obs)` (SB3's `infos[i]["terminal_observation"]`);
//! * a transition that is both terminated and truncated counts as terminated (SB3's
//!   `TimeLimit.truncated = truncated and not terminated`).
//!
//! Seeding is deterministic for a given base seed and number of envs: env `i` is reset for its
//! `k`-th episode (`k = 0, 1, ...`) with [`episode_seed`]`(base_seed, i, k)`. Env `i`'s seeds do
//! not depend on how many other envs there are.

use rayon::prelude::*;

use crate::error::{Result, RlError};

/// What an environment reports when an episode ends.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpisodeInfo {
    /// Undiscounted sum of the (raw, unnormalised) rewards of the episode.
    pub episode_return: f64,
    /// Number of decisions (steps) in the episode.
    pub length: usize,
    /// Any other per-episode metric, e.g. `("delay_s_per_veh", 31.2)`. The trainer logs the mean
    /// of each key over the episodes finished in a rollout.
    pub extra: Vec<(String, f64)>,
}

/// The result of one [`Env::step`].
#[derive(Debug, Clone, PartialEq)]
pub struct Transition {
    /// The observation after the step (the last observation of the episode if it ended).
    pub obs: Vec<f32>,
    /// The reward of the step.
    pub reward: f32,
    /// The episode reached a terminal state: no bootstrapping.
    pub terminated: bool,
    /// The episode was cut (time limit): bootstrapped with `γ^dt · V(obs)`.
    pub truncated: bool,
    /// Discount exponent of this transition: the trainer discounts the next state's value by
    /// `γ^dt` (in GAE, in the truncation bootstrap and in reward normalisation). `1.0` gives
    /// the usual per-step discount; a decision that lasts `dt` time units uses `dt` (with `γ`
    /// then being a per-time-unit discount).
    pub dt: f32,
    /// Episode summary, given when the episode ends. If an env gives `None` at the end of an
    /// episode, [`VecEnv`] fills in the return and length it counted itself.
    pub info: Option<EpisodeInfo>,
}

impl Transition {
    /// A non-final transition with `dt = 1`.
    pub fn new(obs: Vec<f32>, reward: f32) -> Self {
        Self {
            obs,
            reward,
            terminated: false,
            truncated: false,
            dt: 1.0,
            info: None,
        }
    }

    /// Whether the episode ended (terminated or truncated).
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// A single-agent environment with one continuous action.
pub trait Env: Send {
    /// Size of the observation vector (constant).
    fn obs_dim(&self) -> usize;
    /// Starts a new episode seeded with `seed`; returns its first observation.
    fn reset(&mut self, seed: u64) -> Vec<f32>;
    /// Applies `action`, already clipped to `[-1, 1]` (the policy samples unclipped actions;
    /// only the applied action is clipped, as in SB3).
    fn step(&mut self, action: f32) -> Transition;
}

/// SplitMix64's output function: a bijective 64-bit mixer.
pub fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The reset seed of env `env_index`'s `episode`-th episode (0-based) under `base_seed`:
/// `splitmix64(splitmix64(splitmix64(base_seed) ^ env_index) ^ episode)`.
pub fn episode_seed(base_seed: u64, env_index: usize, episode: u64) -> u64 {
    splitmix64(splitmix64(splitmix64(base_seed) ^ env_index as u64) ^ episode)
}

/// One env's part of a [`VecEnv::step`].
#[derive(Debug, Clone, PartialEq)]
pub struct EnvStep {
    /// Raw reward of the step.
    pub reward: f32,
    /// The episode ended in a terminal state.
    pub terminated: bool,
    /// The episode was truncated and not terminated (bootstrap from [`Self::terminal_obs`]).
    pub truncated: bool,
    /// Discount exponent of the transition ([`Transition::dt`]).
    pub dt: f32,
    /// The last observation of the episode that just ended (`None` if it goes on).
    pub terminal_obs: Option<Vec<f32>>,
    /// The summary of the episode that just ended (`None` if it goes on).
    pub info: Option<EpisodeInfo>,
}

impl EnvStep {
    /// Whether this env's episode ended at this step (it has been reset since).
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// The result of [`VecEnv::step`].
#[derive(Debug, Clone, PartialEq)]
pub struct VecStep {
    /// Next observations, `num_envs × obs_dim`, row-major; for an env whose episode ended this
    /// is the first observation of its new episode.
    pub obs: Vec<f32>,
    /// Per-env rewards, flags and episode-end data.
    pub envs: Vec<EnvStep>,
}

struct Slot<E> {
    env: E,
    index: usize,
    /// Number of resets done so far (the next episode's counter).
    episodes: u64,
    ep_return: f64,
    ep_len: usize,
}

impl<E: Env> Slot<E> {
    fn reset(&mut self, base_seed: u64) -> Vec<f32> {
        let seed = episode_seed(base_seed, self.index, self.episodes);
        self.episodes += 1;
        self.ep_return = 0.0;
        self.ep_len = 0;
        self.env.reset(seed)
    }

    fn step(&mut self, action: f32, base_seed: u64) -> (Vec<f32>, EnvStep) {
        let t = self.env.step(action);
        self.ep_return += f64::from(t.reward);
        self.ep_len += 1;
        let done = t.done();
        let mut step = EnvStep {
            reward: t.reward,
            terminated: t.terminated,
            truncated: t.truncated && !t.terminated,
            dt: t.dt,
            terminal_obs: None,
            info: None,
        };
        if !done {
            return (t.obs, step);
        }
        step.info = Some(t.info.unwrap_or(EpisodeInfo {
            episode_return: self.ep_return,
            length: self.ep_len,
            extra: Vec::new(),
        }));
        step.terminal_obs = Some(t.obs);
        (self.reset(base_seed), step)
    }
}

/// `N` environments stepped in parallel with automatic reset (see the module docs).
///
/// With more than one env, steps run on a dedicated rayon pool of `min(N, cores)` threads (not
/// the global pool, which candle uses for its matrix products).
pub struct VecEnv<E: Env> {
    slots: Vec<Slot<E>>,
    base_seed: u64,
    obs_dim: usize,
    pool: Option<rayon::ThreadPool>,
}

impl<E: Env> VecEnv<E> {
    /// Wraps `envs` (at least one, all with the same observation size). Env `i` is seeded from
    /// `base_seed`, `i` and its episode counter ([`episode_seed`]).
    pub fn new(envs: Vec<E>, base_seed: u64) -> Result<Self> {
        let Some(first) = envs.first() else {
            return Err(RlError::Env("VecEnv needs at least one environment".into()));
        };
        let obs_dim = first.obs_dim();
        if let Some((i, e)) = envs
            .iter()
            .enumerate()
            .find(|(_, e)| e.obs_dim() != obs_dim)
        {
            return Err(RlError::Env(format!(
                "env {i} has observation size {}, env 0 has {obs_dim}",
                e.obs_dim()
            )));
        }
        let n = envs.len();
        let pool = if n > 1 {
            let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n.min(cores).max(1))
                .thread_name(|i| format!("vecenv-{i}"))
                .build()
                .map_err(|e| RlError::Env(format!("cannot start the env thread pool: {e}")))?;
            Some(pool)
        } else {
            None
        };
        let slots = envs
            .into_iter()
            .enumerate()
            .map(|(index, env)| Slot {
                env,
                index,
                episodes: 0,
                ep_return: 0.0,
                ep_len: 0,
            })
            .collect();
        Ok(Self {
            slots,
            base_seed,
            obs_dim,
            pool,
        })
    }

    /// Number of environments.
    pub fn num_envs(&self) -> usize {
        self.slots.len()
    }

    /// Observation size.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// The base seed.
    pub fn base_seed(&self) -> u64 {
        self.base_seed
    }

    /// The environments (e.g. to read their state).
    pub fn envs(&self) -> impl Iterator<Item = &E> {
        self.slots.iter().map(|s| &s.env)
    }

    fn check_obs(&self, i: usize, obs: &[f32]) -> Result<()> {
        if obs.len() != self.obs_dim {
            return Err(RlError::Env(format!(
                "env {i} returned an observation of size {}, expected {}",
                obs.len(),
                self.obs_dim
            )));
        }
        Ok(())
    }

    /// Resets every env (each with its next episode seed); returns `num_envs × obs_dim`
    /// observations.
    pub fn reset(&mut self) -> Result<Vec<f32>> {
        let seed = self.base_seed;
        let obs: Vec<Vec<f32>> = match &self.pool {
            Some(pool) => {
                let slots = &mut self.slots;
                pool.install(|| slots.par_iter_mut().map(|s| s.reset(seed)).collect())
            }
            None => self.slots.iter_mut().map(|s| s.reset(seed)).collect(),
        };
        let mut flat = Vec::with_capacity(self.num_envs() * self.obs_dim);
        for (i, o) in obs.iter().enumerate() {
            self.check_obs(i, o)?;
            flat.extend_from_slice(o);
        }
        Ok(flat)
    }

    /// Steps env `i` with `actions[i]` (already clipped), in parallel, resetting the envs whose
    /// episode ended.
    pub fn step(&mut self, actions: &[f32]) -> Result<VecStep> {
        if actions.len() != self.num_envs() {
            return Err(RlError::Env(format!(
                "{} actions for {} envs",
                actions.len(),
                self.num_envs()
            )));
        }
        let seed = self.base_seed;
        let out: Vec<(Vec<f32>, EnvStep)> = match &self.pool {
            Some(pool) => {
                let slots = &mut self.slots;
                pool.install(|| {
                    slots
                        .par_iter_mut()
                        .zip(actions.par_iter())
                        .map(|(s, &a)| s.step(a, seed))
                        .collect()
                })
            }
            None => self
                .slots
                .iter_mut()
                .zip(actions)
                .map(|(s, &a)| s.step(a, seed))
                .collect(),
        };
        let mut obs = Vec::with_capacity(self.num_envs() * self.obs_dim);
        let mut envs = Vec::with_capacity(self.num_envs());
        for (i, (o, s)) in out.into_iter().enumerate() {
            self.check_obs(i, &o)?;
            if let Some(t) = &s.terminal_obs {
                self.check_obs(i, t)?;
            }
            obs.extend_from_slice(&o);
            envs.push(s);
        }
        Ok(VecStep { obs, envs })
    }
}
