//! Short trainings on the toy target-reaching task: learning, determinism, seeding.

mod common;

use common::TargetEnv;
use greentime_rl::{
    Control, Env, NoCallback, Ppo, PpoConfig, RolloutLog, VecEnv, episode_seed, evaluate,
};

const HORIZON: usize = 16;

fn toy_config(seed: u64, n_envs: usize) -> PpoConfig {
    PpoConfig {
        learning_rate: 1e-3,
        n_steps: 256 / n_envs,
        batch_size: 64,
        n_epochs: 10,
        gamma: 0.9,
        gae_lambda: 0.95,
        pi_layers: vec![32, 32],
        vf_layers: vec![32, 32],
        total_timesteps: 16_384,
        seed,
        n_envs,
        ..PpoConfig::default()
    }
}

fn envs(n: usize) -> Vec<TargetEnv> {
    (0..n).map(|_| TargetEnv::new(HORIZON)).collect()
}

fn eval_return(ppo: &Ppo) -> f64 {
    let seeds: Vec<u64> = (1000..1050).collect();
    let eps = evaluate(
        &ppo.policy().unwrap(),
        &mut TargetEnv::new(HORIZON),
        &seeds,
        1000,
    )
    .unwrap();
    eps.iter().map(|e| e.episode_return).sum::<f64>() / eps.len() as f64
}

#[test]
fn ppo_learns_the_target_task() {
    let mut ppo = Ppo::new(toy_config(1, 2), 2).unwrap();
    let before = eval_return(&ppo);
    let mut venv = VecEnv::new(envs(2), 42).unwrap();
    let mut seen = 0;
    let mut cb = |_: &Ppo, log: &RolloutLog| {
        seen += 1;
        assert!(log.update.policy_loss.is_finite() && log.update.value_loss.is_finite());
        assert_eq!(log.extra.len(), 1, "{:?}", log.extra);
        Ok(Control::Continue)
    };
    let result = ppo.learn(&mut venv, &mut cb).unwrap();
    let after = eval_return(&ppo);
    assert_eq!(seen, 64);
    assert_eq!(result.num_timesteps, 16_384);
    // Uniform targets on [-0.8, 0.8]: the initial policy (mean ≈ 0) loses E[t²] = 0.213 per
    // step, −3.4 per episode; the optimum is 0. Required: 90% of that loss removed.
    assert!(before < -2.5, "before {before}");
    assert!(after > 0.1 * before, "before {before}, after {after}");
    let last = result.logs.last().unwrap();
    assert!(last.update.explained_variance.is_finite());
    assert!(result.timing.env_s > 0.0 && result.timing.update_s > 0.0);
    eprintln!(
        "toy task: deterministic return {before:.3} -> {after:.3}; {:?}",
        result.timing
    );
}

fn run_logs(seed: u64, n_envs: usize, normalize: bool) -> Vec<RolloutLog> {
    let config = PpoConfig {
        total_timesteps: 1024,
        normalize_obs: normalize,
        normalize_reward: normalize,
        ..toy_config(seed, n_envs)
    };
    let mut ppo = Ppo::new(config, 2).unwrap();
    let mut venv = VecEnv::new(envs(n_envs), seed).unwrap();
    ppo.learn(&mut venv, &mut NoCallback).unwrap().logs
}

fn json(logs: &[RolloutLog]) -> String {
    serde_json::to_string(logs).unwrap()
}

#[test]
fn same_seed_and_envs_give_identical_logs() {
    for (n_envs, normalize) in [(1, false), (2, true), (4, false)] {
        let a = run_logs(3, n_envs, normalize);
        let b = run_logs(3, n_envs, normalize);
        assert_eq!(a.len(), 4);
        assert_eq!(json(&a), json(&b), "n_envs {n_envs}");
    }
    assert_ne!(json(&run_logs(3, 2, false)), json(&run_logs(4, 2, false)));
}

#[test]
fn vecenv_seeds_each_env_from_base_seed_and_episode() {
    // Env i's episode k starts from episode_seed(base, i, k), whatever the number of envs and
    // whether the envs run in parallel.
    let mut solo = TargetEnv::new(3);
    let expected: Vec<Vec<f32>> = (0..3).map(|k| solo.reset(episode_seed(9, 1, k))).collect();
    let mut venv = VecEnv::new(
        envs(3)
            .into_iter()
            .map(|mut e| {
                e.horizon = 3;
                e
            })
            .collect(),
        9,
    )
    .unwrap();
    let first = venv.reset().unwrap();
    assert_eq!(first[2..4], expected[0][..]);
    let mut starts = vec![];
    for _ in 0..6 {
        let s = venv.step(&[0.0, 0.0, 0.0]).unwrap();
        if s.envs[1].done() {
            assert!(s.envs[1].truncated && s.envs[1].terminal_obs.is_some());
            assert_eq!(s.envs[1].info.as_ref().unwrap().length, 3);
            starts.push(s.obs[2..4].to_vec());
        }
    }
    assert_eq!(starts, expected[1..]);
}

#[test]
fn rejects_mismatched_envs() {
    let mut ppo = Ppo::new(toy_config(0, 2), 2).unwrap();
    let mut venv = VecEnv::new(envs(1), 0).unwrap();
    assert!(ppo.learn(&mut venv, &mut NoCallback).is_err());
    assert!(
        Ppo::new(
            PpoConfig {
                batch_size: 4096,
                n_steps: 8,
                ..PpoConfig::default()
            },
            2
        )
        .is_err()
    );
}
