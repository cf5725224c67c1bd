//! Behaviour cloning: a warm start for PPO from a teacher's actions (e.g. a classical
//! controller's or a lookahead's decisions on the states it visits). The policy's mean action
//! is fitted to the teacher's by least squares, in minibatches with the trainer's own Adam and
//! gradient clipping; the observation statistics are updated with the teacher's states first,
//! so that the normalised inputs the policy learns on are those PPO will then feed it.

use candle_core::{Device, Tensor};
use rand::seq::SliceRandom;

use crate::error::{Result, RlError};
use crate::optim::{Adam, clip_grad_norm, gradients};
use crate::ppo::{ACT_DIM, Ppo};

/// How long and how fast behaviour cloning fits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImitationConfig {
    /// Passes over the data.
    pub epochs: usize,
    /// Samples per minibatch.
    pub batch_size: usize,
    /// Adam's step size (an optimiser of its own: PPO's Adam state is left as it was).
    pub learning_rate: f64,
}

impl Default for ImitationConfig {
    fn default() -> ImitationConfig {
        ImitationConfig {
            epochs: 20,
            batch_size: 256,
            learning_rate: 1e-3,
        }
    }
}

impl Ppo {
    /// Fits the policy's mean action to `actions` (one per row of `obs`, raw observations,
    /// row-major); returns the last pass's mean squared error. The value network and the
    /// log-std are left as they are.
    pub fn imitate(
        &mut self,
        obs: &[f32],
        actions: &[f32],
        config: ImitationConfig,
    ) -> Result<f64> {
        let dim = self.obs_dim();
        let n = actions.len();
        if n == 0 || obs.len() != n * dim {
            return Err(RlError::Config(format!(
                "imitation needs one observation of {dim} values per action: got {} values for {n} actions",
                obs.len()
            )));
        }
        if obs.iter().chain(actions).any(|x| !x.is_finite()) {
            return Err(RlError::Config(
                "imitation data hold a NaN or an infinite value".into(),
            ));
        }
        let x = match &mut self.obs_norm {
            Some(norm) => {
                norm.rms.update(obs);
                norm.normalize(obs)
            }
            None => obs.to_vec(),
        };
        let batch = config.batch_size.max(1);
        let sizes: Vec<usize> = self.ac.vars().iter().map(|v| v.elem_count()).collect();
        let c = &self.config;
        let mut adam = Adam::new(
            &sizes,
            config.learning_rate,
            c.adam_beta1,
            c.adam_beta2,
            c.adam_eps,
        );
        let mut indices: Vec<usize> = (0..n).collect();
        let mut last = f64::NAN;
        for _ in 0..config.epochs {
            indices.shuffle(&mut self.shuffle_rng);
            let (mut sum, mut count) = (0.0, 0usize);
            for chunk in indices.chunks(batch) {
                let b = chunk.len();
                let mut rows = Vec::with_capacity(b * dim);
                let mut target = Vec::with_capacity(b * ACT_DIM);
                for &i in chunk {
                    rows.extend_from_slice(&x[i * dim..(i + 1) * dim]);
                    target.push(actions[i]);
                }
                let dev = Device::Cpu;
                let rows = Tensor::from_vec(rows, (b, dim), &dev)?;
                let target = Tensor::from_vec(target, (b, ACT_DIM), &dev)?;
                let mean = self.ac.trainable().action_mean(&rows)?;
                let loss = (mean - target)?.sqr()?.mean_all()?;
                let mut grads = gradients(&loss, self.ac.vars())?;
                clip_grad_norm(&mut grads, self.config.max_grad_norm);
                adam.step(self.ac.vars(), &grads)?;
                sum += f64::from(loss.to_scalar::<f32>()?) * b as f64;
                count += b;
            }
            last = sum / count as f64;
        }
        Ok(last)
    }
}
