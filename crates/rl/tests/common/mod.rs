//! Toy environments shared by the integration tests.
#![allow(dead_code)]

use greentime_rl::{Env, EpisodeInfo, Transition};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// 1-D target reaching: each step shows a target in [-0.8, 0.8]; reward −(action − target)².
/// Episodes are truncated after `horizon` steps. Observation: [target, t / horizon].
pub struct TargetEnv {
    pub horizon: usize,
    t: usize,
    target: f32,
    err_sum: f64,
    ret: f64,
    rng: ChaCha8Rng,
}

impl TargetEnv {
    pub fn new(horizon: usize) -> Self {
        Self {
            horizon,
            t: 0,
            target: 0.0,
            err_sum: 0.0,
            ret: 0.0,
            rng: ChaCha8Rng::seed_from_u64(0),
        }
    }

    fn obs(&self) -> Vec<f32> {
        vec![self.target, self.t as f32 / self.horizon as f32]
    }
}

impl Env for TargetEnv {
    fn obs_dim(&self) -> usize {
        2
    }

    fn reset(&mut self, seed: u64) -> Vec<f32> {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        self.t = 0;
        self.err_sum = 0.0;
        self.ret = 0.0;
        self.target = self.rng.random_range(-0.8f32..0.8);
        self.obs()
    }

    fn step(&mut self, action: f32) -> Transition {
        let err = (action - self.target).abs();
        let reward = -(err * err);
        self.err_sum += f64::from(err);
        self.ret += f64::from(reward);
        self.t += 1;
        self.target = self.rng.random_range(-0.8f32..0.8);
        let mut tr = Transition::new(self.obs(), reward);
        if self.t == self.horizon {
            tr.truncated = true;
            tr.info = Some(EpisodeInfo {
                episode_return: self.ret,
                length: self.t,
                extra: vec![("mean_abs_err".into(), self.err_sum / self.t as f64)],
            });
        }
        tr
    }
}

/// A scripted env for GAE checks: observation [0], rewards 1, 2, 3, ... (a global counter),
/// episode ends at the given global steps (`Some(true)` = truncated, `Some(false)` =
/// terminated), per-step `dt` from a list.
pub struct ScriptedEnv {
    pub ends: Vec<(usize, bool)>,
    pub dts: Vec<f32>,
    pub k: usize,
}

impl Env for ScriptedEnv {
    fn obs_dim(&self) -> usize {
        1
    }

    fn reset(&mut self, _seed: u64) -> Vec<f32> {
        vec![0.0]
    }

    fn step(&mut self, _action: f32) -> Transition {
        let mut tr = Transition::new(vec![0.0], (self.k + 1) as f32);
        tr.dt = self.dts.get(self.k).copied().unwrap_or(1.0);
        if let Some(&(_, truncated)) = self.ends.iter().find(|(s, _)| *s == self.k) {
            if truncated {
                tr.truncated = true;
            } else {
                tr.terminated = true;
            }
        }
        self.k += 1;
        tr
    }
}
