//! Policy files: round trip, resume state, and the errors for damaged files.

mod common;

use std::path::Path;

use common::TargetEnv;
use greentime_rl::checkpoint::{MANIFEST_FILE, OPTIMIZER_FILE, WEIGHTS_FILE};
use greentime_rl::{
    CheckpointEvery, NoCallback, Policy, Ppo, PpoConfig, RlError, VecEnv, latest_checkpoint,
};

fn small_config() -> PpoConfig {
    PpoConfig {
        n_steps: 64,
        batch_size: 32,
        n_epochs: 2,
        pi_layers: vec![16, 16],
        vf_layers: vec![16, 16],
        total_timesteps: 128,
        normalize_obs: true,
        normalize_reward: true,
        seed: 11,
        ..PpoConfig::default()
    }
}

/// A trainer after two short rollouts, saved to `dir`.
fn trained(dir: &Path) -> Ppo {
    let mut ppo = Ppo::new(small_config(), 2).unwrap();
    let mut venv = VecEnv::new(vec![TargetEnv::new(20)], 5).unwrap();
    ppo.learn(&mut venv, &mut NoCallback).unwrap();
    ppo.save(dir, serde_json::json!({"scenario": "toy", "run": 3}))
        .unwrap();
    ppo
}

fn probe_obs() -> Vec<Vec<f32>> {
    (0..25)
        .map(|i| vec![(i as f32 - 12.0) * 0.07, (i % 5) as f32 / 5.0])
        .collect()
}

#[test]
fn save_load_gives_identical_actions_and_state() {
    let tmp = tempfile::tempdir().unwrap();
    let ppo = trained(tmp.path());
    let live = ppo.policy().unwrap();
    let (loaded, manifest) = Policy::load(tmp.path(), Some(2)).unwrap();
    assert_eq!(manifest.metadata["scenario"], "toy");
    assert_eq!(manifest.num_timesteps, 128);
    assert_eq!(manifest.seed, 11);
    assert_eq!(manifest.crate_version, env!("CARGO_PKG_VERSION"));
    assert_eq!(manifest.config.as_ref(), Some(ppo.config()));
    assert_eq!(loaded.obs_normalizer(), ppo.obs_normalizer());
    for obs in probe_obs() {
        let a = live.act_deterministic(&obs).unwrap();
        let b = loaded.act_deterministic(&obs).unwrap();
        assert_eq!(a[0].to_bits(), b[0].to_bits(), "obs {obs:?}");
        assert_eq!(live.value(&obs).unwrap(), loaded.value(&obs).unwrap());
    }
    // The trainer checkpoint restores Adam's moments, counters and RNG positions.
    let (resumed, _) = Ppo::load(tmp.path(), Some(2)).unwrap();
    assert_eq!(resumed.optimizer(), ppo.optimizer());
    assert_eq!(resumed.num_timesteps(), ppo.num_timesteps());
    assert_eq!(resumed.n_rollouts(), ppo.n_rollouts());
    // A bare policy saved from the loaded one loads again with the same actions.
    let again = tmp.path().join("again");
    loaded.save(&again, serde_json::Value::Null).unwrap();
    let (twice, m2) = Policy::load(&again, None).unwrap();
    assert!(m2.config.is_none() && m2.optimizer.is_none());
    let obs = &probe_obs()[3];
    assert_eq!(
        twice.act_deterministic(obs).unwrap()[0].to_bits(),
        live.act_deterministic(obs).unwrap()[0].to_bits()
    );
    // ...but it cannot be resumed from.
    assert!(matches!(
        Ppo::load(&again, None),
        Err(RlError::Manifest { .. })
    ));
}

#[test]
fn resumed_training_continues() {
    let tmp = tempfile::tempdir().unwrap();
    trained(tmp.path());
    let (mut ppo, _) = Ppo::load(tmp.path(), Some(2)).unwrap();
    ppo.set_total_timesteps(256);
    let mut venv = VecEnv::new(vec![TargetEnv::new(20)], 5).unwrap();
    let r = ppo.learn(&mut venv, &mut NoCallback).unwrap();
    assert_eq!(r.logs.len(), 2);
    assert_eq!(r.logs[0].rollout, 3);
    assert_eq!(r.num_timesteps, 256);
}

fn message(e: &RlError) -> String {
    e.to_string()
}

#[test]
fn damaged_files_give_clear_errors() {
    let tmp = tempfile::tempdir().unwrap();
    trained(tmp.path());
    let dir = tmp.path();
    let weights = dir.join(WEIGHTS_FILE);
    let bytes = std::fs::read(&weights).unwrap();

    // Observation size other than expected.
    let e = Policy::load(dir, Some(7)).unwrap_err();
    assert!(
        matches!(
            e,
            RlError::ObsDimMismatch {
                expected: 7,
                found: 2,
                ..
            }
        ),
        "{e}"
    );
    assert!(
        message(&e).contains("size 2") && message(&e).contains(MANIFEST_FILE),
        "{e}"
    );

    // Truncated weights.
    std::fs::write(&weights, &bytes[..bytes.len() / 2]).unwrap();
    let e = Policy::load(dir, Some(2)).unwrap_err();
    assert!(matches!(e, RlError::Weights { .. }), "{e}");
    assert!(
        message(&e).contains(WEIGHTS_FILE) && message(&e).contains("truncated"),
        "{e}"
    );

    // One flipped byte in the tensor data.
    let mut flipped = bytes.clone();
    let last = flipped.len() - 3;
    flipped[last] ^= 0x40;
    std::fs::write(&weights, &flipped).unwrap();
    let e = Policy::load(dir, Some(2)).unwrap_err();
    assert!(matches!(e, RlError::Weights { .. }), "{e}");
    assert!(message(&e).contains("corrupted"), "{e}");

    // Missing weights.
    std::fs::remove_file(&weights).unwrap();
    let e = Policy::load(dir, Some(2)).unwrap_err();
    assert!(matches!(e, RlError::Missing { .. }), "{e}");
    assert!(
        message(&e).contains(WEIGHTS_FILE) && message(&e).contains("missing"),
        "{e}"
    );
    std::fs::write(&weights, &bytes).unwrap();
    Policy::load(dir, Some(2)).unwrap();

    // Damaged optimizer state: the policy still loads, resuming does not.
    let opt = dir.join(OPTIMIZER_FILE);
    let opt_bytes = std::fs::read(&opt).unwrap();
    std::fs::write(&opt, &opt_bytes[..100]).unwrap();
    Policy::load(dir, Some(2)).unwrap();
    let e = Ppo::load(dir, Some(2)).err().unwrap();
    assert!(message(&e).contains(OPTIMIZER_FILE), "{e}");

    // Manifest: not JSON, wrong format, missing.
    let manifest = dir.join(MANIFEST_FILE);
    let text = std::fs::read_to_string(&manifest).unwrap();
    std::fs::write(&manifest, &text[..text.len() / 2]).unwrap();
    let e = Policy::load(dir, None).unwrap_err();
    assert!(matches!(e, RlError::Manifest { .. }), "{e}");
    assert!(message(&e).contains(MANIFEST_FILE), "{e}");
    std::fs::write(
        &manifest,
        text.replace("greentime-rl/ppo-policy", "something-else"),
    )
    .unwrap();
    let e = Policy::load(dir, None).unwrap_err();
    assert!(message(&e).contains("format"), "{e}");
    std::fs::remove_file(&manifest).unwrap();
    let e = Policy::load(dir, None).unwrap_err();
    assert!(matches!(e, RlError::Missing { .. }), "{e}");

    // A valid safetensors file that lacks a tensor the manifest's layout needs.
    let other = tmp.path().join("other");
    let cfg = PpoConfig {
        pi_layers: vec![8],
        vf_layers: vec![8],
        ..small_config()
    };
    Ppo::new(cfg, 2)
        .unwrap()
        .save(&other, serde_json::Value::Null)
        .unwrap();
    std::fs::write(&manifest, text).unwrap();
    std::fs::copy(other.join(WEIGHTS_FILE), &weights).unwrap();
    // The checksum catches it first; the message names the weights file.
    let e = Policy::load(dir, None).unwrap_err();
    assert!(
        matches!(e, RlError::Weights { .. }) && message(&e).contains(WEIGHTS_FILE),
        "{e}"
    );
}

#[test]
fn checkpoint_every_and_latest() {
    let tmp = tempfile::tempdir().unwrap();
    let mut ppo = Ppo::new(
        PpoConfig {
            total_timesteps: 256,
            ..small_config()
        },
        2,
    )
    .unwrap();
    let mut venv = VecEnv::new(vec![TargetEnv::new(20)], 5).unwrap();
    let mut cb = CheckpointEvery::new(tmp.path(), 100, serde_json::json!({"k": 1}));
    ppo.learn(&mut venv, &mut cb).unwrap();
    let mut names: Vec<String> = std::fs::read_dir(tmp.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    // Rollouts end at 64, 128, 192, 256 steps: the 100 and 200 marks are passed at 128, 256.
    assert_eq!(names, ["step-000000000128", "step-000000000256"]);
    let latest = latest_checkpoint(tmp.path()).unwrap();
    assert!(latest.ends_with("step-000000000256"));
    let (resumed, m) = Ppo::load(&latest, Some(2)).unwrap();
    assert_eq!(
        (resumed.num_timesteps(), m.metadata["k"].as_i64()),
        (256, Some(1))
    );
}

#[test]
fn non_finite_weights_and_impossible_statistics_do_not_load() {
    let tmp = tempfile::tempdir().unwrap();
    trained(tmp.path());
    let dir = tmp.path();
    let weights = dir.join(WEIGHTS_FILE);
    let manifest = dir.join(MANIFEST_FILE);
    let bytes = std::fs::read(&weights).unwrap();
    let text = std::fs::read_to_string(&manifest).unwrap();

    // a NaN in the last tensor's data, with the manifest's checksum made to match
    let mut nan = bytes.clone();
    let n = nan.len();
    nan[n - 4..].copy_from_slice(&f32::NAN.to_le_bytes());
    std::fs::write(&weights, &nan).unwrap();
    let mut m: serde_json::Value = serde_json::from_str(&text).unwrap();
    m["weights"]["fnv1a64"] = format!("{:016x}", greentime_rl::checkpoint::fnv1a64(&nan)).into();
    std::fs::write(&manifest, m.to_string()).unwrap();
    let e = Policy::load(dir, Some(2)).unwrap_err();
    assert!(matches!(e, RlError::Weights { .. }), "{e}");
    assert!(
        message(&e).contains(WEIGHTS_FILE)
            && message(&e).contains("NaN")
            && message(&e).contains("expected finite weights"),
        "{e}"
    );
    std::fs::write(&weights, &bytes).unwrap();

    // a negative variance of the observation statistics (JSON has no NaN)
    let mut m: serde_json::Value = serde_json::from_str(&text).unwrap();
    m["obs_norm"]["rms"]["var"][1] = serde_json::json!(-1.0);
    std::fs::write(&manifest, m.to_string()).unwrap();
    let e = Policy::load(dir, Some(2)).unwrap_err();
    assert!(matches!(e, RlError::Manifest { .. }), "{e}");
    let e = message(&e);
    assert!(
        e.contains(MANIFEST_FILE) && e.contains("obs_norm.rms.var[1] is -1"),
        "{e}"
    );
    std::fs::write(&manifest, &text).unwrap();
    Policy::load(dir, Some(2)).unwrap();
}
