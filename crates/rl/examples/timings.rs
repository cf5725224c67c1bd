//! Times one PPO gradient step (minibatch 1024, the study's [128,128] tanh MLPs, loss,
//! backward, global-norm clipping, Adam) and single-observation inference, with candle's tanh
//! with this crate's fast tanh op, and with the fused bias+tanh op.
//!
//! ```text
//! cargo run --release -p greentime-rl --example timings [obs_dim [candle|fastop|fused]]
//! ```
//!
//! Runs candle on one thread (`RAYON_NUM_THREADS=1`) unless the variable is already set.

use std::time::Instant;

use candle_core::{Device, Tensor};
use greentime_rl::loss::ppo_loss;
use greentime_rl::optim::{Adam, clip_grad_norm, gradients};
use greentime_rl::{
    ActorCritic, Env, NetLayout, Policy, Ppo, PpoConfig, TanhImpl, Transition, VecEnv,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

fn randn(n: usize, rng: &mut ChaCha8Rng) -> Vec<f32> {
    (0..n).map(|_| StandardNormal.sample(&mut *rng)).collect()
}

struct Times {
    forward_ms: f64,
    backward_ms: f64,
    adam_ms: f64,
    step_ms: f64,
    infer_us: f64,
    infer_value_us: f64,
}

fn measure(imp: TanhImpl, obs_dim: usize) -> greentime_rl::Result<Times> {
    let cfg = PpoConfig::default();
    let layout = NetLayout {
        obs_dim,
        act_dim: 1,
        pi_layers: cfg.pi_layers.clone(),
        vf_layers: cfg.vf_layers.clone(),
    };
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let ac = ActorCritic::new(layout.clone(), 0.0, true, imp, &mut rng)?;
    let sizes: Vec<usize> = ac.vars().iter().map(|v| v.elem_count()).collect();
    let mut adam = Adam::new(&sizes, 3e-4, 0.9, 0.999, 1e-5);
    let b = cfg.batch_size;
    let dev = Device::Cpu;
    let obs = Tensor::from_vec(randn(b * obs_dim, &mut rng), (b, obs_dim), &dev)?;
    let act = Tensor::from_vec(randn(b, &mut rng), (b, 1), &dev)?;
    let old_lp = Tensor::from_vec(randn(b, &mut rng), b, &dev)?.affine(0.1, -1.4)?;
    let adv = Tensor::from_vec(randn(b, &mut rng), b, &dev)?;
    let ret = Tensor::from_vec(randn(b, &mut rng), b, &dev)?;
    let net = ac.trainable();
    let (warm, iters) = (10, 100);
    let (mut tf, mut tb, mut ta, mut tt) = (0.0, 0.0, 0.0, 0.0);
    for i in 0..warm + iters {
        let t0 = Instant::now();
        let (lp, v, ent) = net.evaluate_actions(&obs, &act)?;
        let terms = ppo_loss(&lp, &old_lp, &adv, &v, &ret, &ent, 0.1, 0.01, 0.5)?;
        let t1 = Instant::now();
        let mut grads = gradients(&terms.loss, ac.vars())?;
        clip_grad_norm(&mut grads, 0.5);
        let t2 = Instant::now();
        adam.step(ac.vars(), &grads)?;
        let t3 = Instant::now();
        if i >= warm {
            tf += (t1 - t0).as_secs_f64();
            tb += (t2 - t1).as_secs_f64();
            ta += (t3 - t2).as_secs_f64();
            tt += (t3 - t0).as_secs_f64();
        }
    }
    let policy = Policy::new(ac.snapshot()?, None)?;
    let one = randn(obs_dim, &mut rng);
    let n = 20_000;
    let mut sink = 0f32;
    for _ in 0..1000 {
        sink += policy.act_deterministic(&one)?[0];
    }
    let t = Instant::now();
    for _ in 0..n {
        sink += policy.act_deterministic(&one)?[0];
    }
    let infer_us = t.elapsed().as_secs_f64() / n as f64 * 1e6;
    // The rollout path: mean and value of one observation.
    let rollout_net = ac.detached();
    let t = Instant::now();
    for _ in 0..n {
        let x = Tensor::from_slice(&one, (1, obs_dim), &dev)?;
        let m: Vec<f32> = rollout_net.action_mean(&x)?.flatten_all()?.to_vec1()?;
        let v: Vec<f32> = rollout_net.value(&x)?.to_vec1()?;
        sink += m[0] + v[0];
    }
    let infer_value_us = t.elapsed().as_secs_f64() / n as f64 * 1e6;
    std::hint::black_box(sink);
    let ms = |s: f64| s / iters as f64 * 1e3;
    Ok(Times {
        forward_ms: ms(tf),
        backward_ms: ms(tb),
        adam_ms: ms(ta),
        step_ms: ms(tt),
        infer_us,
        infer_value_us,
    })
}

/// An env with random observations and no dynamics, to time the trainer itself.
struct NoiseEnv {
    obs_dim: usize,
    rng: ChaCha8Rng,
    t: usize,
}

impl Env for NoiseEnv {
    fn obs_dim(&self) -> usize {
        self.obs_dim
    }
    fn reset(&mut self, seed: u64) -> Vec<f32> {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        self.t = 0;
        randn(self.obs_dim, &mut self.rng)
    }
    fn step(&mut self, action: f32) -> Transition {
        self.t += 1;
        let mut t = Transition::new(randn(self.obs_dim, &mut self.rng), -action * action);
        t.truncated = self.t == 96;
        t
    }
}

/// One rollout (2048 steps, 1 env) and its update (10 epochs of 2 minibatches of 1024).
fn rollout_and_update(imp: TanhImpl, obs_dim: usize) -> greentime_rl::Result<(f64, f64)> {
    let config = PpoConfig {
        tanh_impl: imp,
        normalize_obs: true,
        ..PpoConfig::default()
    };
    let mut ppo = Ppo::new(config, obs_dim)?;
    let env = NoiseEnv {
        obs_dim,
        rng: ChaCha8Rng::seed_from_u64(0),
        t: 0,
    };
    let mut venv = VecEnv::new(vec![env], 0)?;
    let mut collect = 0.0;
    let mut update = 0.0;
    for _ in 0..3 {
        let t = Instant::now();
        ppo.collect_rollout(&mut venv)?;
        collect += t.elapsed().as_secs_f64();
        let t = Instant::now();
        ppo.update()?;
        update += t.elapsed().as_secs_f64();
    }
    Ok((collect / 3.0 * 1e3, update / 3.0 * 1e3))
}

fn main() -> greentime_rl::Result<()> {
    // SAFETY: first thing in main, no other thread exists yet.
    unsafe { greentime_rl::set_candle_threads(1) };
    let obs_dim: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(16);
    println!(
        "obs_dim {obs_dim}, minibatch 1024, pi/vf [128,128] tanh, RAYON_NUM_THREADS={}",
        std::env::var("RAYON_NUM_THREADS").unwrap_or_default()
    );
    println!(
        "{:<12} {:>10} {:>11} {:>9} {:>12} {:>16} {:>20}",
        "tanh", "fwd+loss", "bwd+clip", "adam", "step total", "act(1 obs)", "mean+value(1 obs)"
    );
    // the second argument, if any, names the one implementation to time
    let only = std::env::args().nth(2);
    let imps: Vec<TanhImpl> = [TanhImpl::Candle, TanhImpl::FastOp, TanhImpl::Fused]
        .into_iter()
        .filter(|imp| {
            only.as_deref()
                .is_none_or(|o| o.eq_ignore_ascii_case(&format!("{imp:?}")))
        })
        .collect();
    for &imp in &imps {
        let name = format!("{imp:?}");
        let t = measure(imp, obs_dim)?;
        println!(
            "{:<12} {:>8.2}ms {:>9.2}ms {:>7.2}ms {:>10.2}ms {:>14.1}µs {:>18.1}µs",
            name, t.forward_ms, t.backward_ms, t.adam_ms, t.step_ms, t.infer_us, t.infer_value_us
        );
    }
    println!("\nper rollout (2048 steps of a no-op env, 1 env) and its update (20 minibatches):");
    for &imp in &imps {
        let name = format!("{imp:?}");
        let (c, u) = rollout_and_update(imp, obs_dim)?;
        println!("{name:<12} rollout {c:>7.1}ms   update {u:>7.1}ms");
    }
    Ok(())
}
