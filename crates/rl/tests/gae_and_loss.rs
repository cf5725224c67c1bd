//! GAE and the PPO loss against hand-computed cases.

mod common;

use candle_core::{Device, Tensor, Var};
use common::ScriptedEnv;
use greentime_rl::loss::{normalize_advantages, ppo_loss};
use greentime_rl::{ActorCritic, NetLayout, Ppo, PpoConfig, RolloutBuffer, TanhImpl, VecEnv};
use rand::SeedableRng;

fn close(a: f32, b: f64) -> bool {
    (f64::from(a) - b).abs() < 1e-5
}

#[test]
fn gae_two_envs_by_hand() {
    // env 0: steps r = 1, 2, 3; episode ends (done) after step 1. env 1: r = 10, 20, 30, no end.
    // gamma 0.5, lambda 0.5, V = 1 everywhere, last values 1, last dones [false, true].
    let mut b = RolloutBuffer::new(3, 2, 1, 1);
    // (rewards, episode starts) of each step; observations, actions and log-probs 0, V and dt 1
    for (rewards, starts) in [
        ([1.0, 10.0], [true, true]),
        ([2.0, 20.0], [false, false]),
        ([3.0, 30.0], [true, false]),
    ] {
        b.add(
            &[0.0; 2],
            &[0.0; 2],
            &rewards,
            &starts,
            &[1.0, 1.0],
            &[0.0; 2],
            &[1.0; 2],
        )
        .unwrap();
    }
    assert!(b.is_full());
    b.compute_returns_and_advantage(&[1.0, 1.0], &[false, true], 0.5, 0.5);
    // env 0: step 2: δ = 3 + .5·1 − 1 = 2.5, A = 2.5.
    //        step 1: next is an episode start → δ = 2 − 1 = 1, A = 1.
    //        step 0: δ = 1 + .5 − 1 = .5, A = .5 + .25·1 = .75.
    // env 1: step 2: last done → δ = 30 − 1 = 29, A = 29.
    //        step 1: δ = 20 + .5 − 1 = 19.5, A = 19.5 + .25·29 = 26.75.
    //        step 0: δ = 10 + .5 − 1 = 9.5, A = 9.5 + .25·26.75 = 16.1875.
    let expect = [0.75, 16.1875, 1.0, 26.75, 2.5, 29.0];
    for (i, (&a, e)) in b.advantages.iter().zip(expect).enumerate() {
        assert!(close(a, e), "advantage {i}: {a} vs {e}");
        assert!(close(b.returns[i], e + 1.0));
    }
}

/// A trainer whose value function is the constant `c` (value head weights 0, bias c).
fn constant_value_trainer(c: f32, config: PpoConfig) -> Ppo {
    let layout = NetLayout {
        obs_dim: 1,
        act_dim: 1,
        pi_layers: config.pi_layers.clone(),
        vf_layers: config.vf_layers.clone(),
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let ac = ActorCritic::new(layout.clone(), 0.0, true, TanhImpl::Fused, &mut rng).unwrap();
    let tensors: Vec<Tensor> = layout
        .parameters()
        .iter()
        .zip(ac.vars())
        .map(|((name, shape), v)| match name.as_str() {
            "value_net.weight" => {
                Tensor::zeros(shape.as_slice(), candle_core::DType::F32, &Device::Cpu).unwrap()
            }
            "value_net.bias" => Tensor::new(&[c], &Device::Cpu).unwrap(),
            _ => v.as_tensor().clone(),
        })
        .collect();
    let ac = ActorCritic::from_tensors(layout, &tensors, TanhImpl::Fused).unwrap();
    Ppo::with_actor_critic(config, ac).unwrap()
}

#[test]
fn rollout_bootstraps_truncation_but_not_termination() {
    // Rewards 1..5; step 1 ends by truncation (dt 2 there), step 3 by termination.
    // gamma .9, lambda .8, V ≡ .5.
    let config = PpoConfig {
        n_steps: 5,
        batch_size: 5,
        gamma: 0.9,
        gae_lambda: 0.8,
        pi_layers: vec![4],
        vf_layers: vec![4],
        ..PpoConfig::default()
    };
    let mut ppo = constant_value_trainer(0.5, config);
    let env = ScriptedEnv {
        ends: vec![(1, true), (3, false)],
        dts: vec![1.0, 2.0, 1.0, 1.0, 1.0],
        k: 0,
    };
    let mut venv = VecEnv::new(vec![env], 3).unwrap();
    let (mean_reward, infos) = ppo.collect_rollout(&mut venv).unwrap();
    assert!((mean_reward - 3.0).abs() < 1e-12);
    assert_eq!(infos.len(), 2);
    assert_eq!((infos[0].episode_return, infos[0].length), (3.0, 2));
    assert_eq!((infos[1].episode_return, infos[1].length), (7.0, 2));
    let b = ppo.buffer();
    // Truncated: r1 + γ^dt · V(terminal) = 2 + 0.81 · 0.5; terminated: r3 unchanged.
    let rewards = [1.0, 2.405, 3.0, 4.0, 5.0];
    for (i, (&r, e)) in b.rewards.iter().zip(rewards).enumerate() {
        assert!(close(r, e), "reward {i}: {r} vs {e}");
    }
    assert_eq!(b.episode_starts, [true, false, true, false, true]);
    // Hand-computed, backwards (γ·λ = .72; a step before an episode start has no next value):
    // A4 = 5 + .45 − .5 = 4.95; A3 = 4 − .5 = 3.5; A2 = 3 + .45 − .5 + .72·3.5 = 5.47;
    // A1 = 2.405 − .5 = 1.905; A0 = 1 + .45 − .5 + .72·1.905 = 2.3216.
    let adv = [2.3216, 1.905, 5.47, 3.5, 4.95];
    for (i, (&a, e)) in b.advantages.iter().zip(adv).enumerate() {
        assert!(close(a, e), "advantage {i}: {a} vs {e}");
        assert!(close(b.returns[i], e + 0.5));
    }
}

#[test]
fn clipped_loss_by_hand() {
    let dev = Device::Cpu;
    let ratios = [1.2f64, 0.8, 1.05];
    let lp = Var::from_vec(
        ratios.iter().map(|r| r.ln() as f32).collect::<Vec<_>>(),
        3,
        &dev,
    )
    .unwrap();
    let old = Tensor::zeros(3, candle_core::DType::F32, &dev).unwrap();
    let adv = Tensor::new(&[1.0f32, -1.0, 2.0], &dev).unwrap();
    let values = Tensor::new(&[0.0f32, 1.0, 2.0], &dev).unwrap();
    let returns = Tensor::new(&[1.0f32, 1.0, 0.0], &dev).unwrap();
    let entropy = Tensor::new(1.4f32, &dev).unwrap();
    let t = ppo_loss(
        lp.as_tensor(),
        &old,
        &adv,
        &values,
        &returns,
        &entropy,
        0.1,
        0.01,
        0.5,
    )
    .unwrap();
    // min(r·A, clip(r)·A) = [min(1.2, 1.1), min(−.8, −.9), 2.1] = [1.1, −.9, 2.1].
    let pg = -(1.1 - 0.9 + 2.1) / 3.0;
    let vf = (1.0 + 0.0 + 4.0) / 3.0;
    assert!((t.policy_loss - pg).abs() < 1e-6, "{}", t.policy_loss);
    assert!((t.value_loss - vf).abs() < 1e-6);
    assert!((t.entropy - 1.4).abs() < 1e-6);
    let loss = t.loss.to_scalar::<f32>().unwrap() as f64;
    assert!((loss - (pg - 0.01 * 1.4 + 0.5 * vf)).abs() < 1e-6, "{loss}");
    assert!((t.clip_fraction - 2.0 / 3.0).abs() < 1e-12);
    let kl = ratios.iter().map(|r| (r - 1.0) - r.ln()).sum::<f64>() / 3.0;
    assert!((t.approx_kl - kl).abs() < 1e-6);
    // Gradient w.r.t. the new log-probs: zero where the clipped term is the minimum,
    // −A·r/B where it is not.
    let g = t.loss.backward().unwrap();
    let g: Vec<f32> = g.get(lp.as_tensor()).unwrap().to_vec1().unwrap();
    assert!(g[0].abs() < 1e-7 && g[1].abs() < 1e-7, "{g:?}");
    assert!(close(g[2], -2.0 * 1.05 / 3.0), "{g:?}");
}

#[test]
fn advantage_normalisation_skips_size_one() {
    let mut one = [3.5f32];
    normalize_advantages(&mut one);
    assert_eq!(one, [3.5]);
    let mut three = [1.0f32, 2.0, 3.0];
    normalize_advantages(&mut three);
    // mean 2, unbiased std 1.
    for (a, e) in three.iter().zip([-1.0, 0.0, 1.0]) {
        assert!(close(*a, e), "{three:?}");
    }
}
