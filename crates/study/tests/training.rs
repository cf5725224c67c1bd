//! A short training improves on the untrained policy; a saved policy, loaded, acts exactly as
//! the trained one in memory; a policy for another scenario or a damaged file is refused with the reason.

use greentime_control::mdp::{RewardForm, RewardPreset};
use greentime_rl::{Policy, PpoConfig};
use greentime_scenario::DaySpec;
use greentime_study::evaluate::{evaluate, load_policy, mean_of};
use greentime_study::train::{TrainSpec, train};
use greentime_study::{Backend, Inputs};

fn spec(
    inputs: &Inputs,
    form: RewardForm,
    steps: u64,
    n_steps: usize,
    out: &std::path::Path,
) -> TrainSpec {
    TrainSpec {
        inputs: inputs.clone(),
        preset: RewardPreset::Full,
        form,
        action: Default::default(),
        imitate: None,
        dagger: None,
        on_progress: None,
        ppo: PpoConfig {
            total_timesteps: steps,
            n_steps,
            batch_size: n_steps / 4,
            seed: 3,
            ..PpoConfig::default()
        },
        out: out.to_path_buf(),
        checkpoint_every: 0,
        resume: false,
        progress: false,
    }
}

#[test]
fn short_training_beats_the_untrained_policy() {
    // 10-h episodes so that the morning peak (hours 7-9) is in every episode
    let inputs = Inputs::default_for(DaySpec::AverageWeekday, 1.0, 10 * 3600);
    let dir = tempfile::tempdir().unwrap();
    let untrained = dir.path().join("untrained");
    let trained = dir.path().join("trained");
    // one rollout of 64 decisions: saved before it learned anything much
    train(&spec(&inputs, RewardForm::PerSecond, 1, 64, &untrained)).unwrap();
    let outcome = train(&spec(
        &inputs,
        RewardForm::PerSecond,
        24 * 1024,
        1024,
        &trained,
    ))
    .unwrap();
    assert!(outcome.num_timesteps >= 24 * 1024);
    let seeds = [10, 11];
    let delay = |dir: &std::path::Path| {
        let (p, _) = load_policy(dir, &inputs).unwrap();
        let runs = evaluate(
            Some(&greentime_study::PolicyController::duration(p, "policy")),
            &inputs,
            &seeds,
            Backend::Native,
            None,
            50.0,
        )
        .unwrap();
        mean_of(&runs[0].runs, |m| m.delay_s_per_veh)
    };
    let (before, after) = (delay(&untrained), delay(&trained));
    eprintln!("delay untrained {before:.2}, trained {after:.2} s/veh");
    // the untrained policy's mean action is ~0 (a 37.5-s green); learning must cut delay by 20%
    assert!(
        after < 0.8 * before,
        "delay {before:.2} -> {after:.2} s/veh"
    );

    // the saved policy, loaded, is the one training returned
    let (loaded, _) = load_policy(&trained, &inputs).unwrap();
    assert_acts_as(&loaded, &outcome.policy);
}

/// `loaded` gives exactly `live`'s deterministic actions and values on a spread of
/// observations.
fn assert_acts_as(loaded: &Policy, live: &Policy) {
    assert_eq!(loaded.obs_dim(), live.obs_dim());
    for k in 0..50 {
        let obs: Vec<f32> = (0..live.obs_dim())
            .map(|i| ((i * 7 + k) % 13) as f32 * 1.5)
            .collect();
        assert_eq!(
            loaded.act_deterministic(&obs).unwrap(),
            live.act_deterministic(&obs).unwrap(),
            "action at {obs:?}"
        );
        assert_eq!(
            loaded.value(&obs).unwrap(),
            live.value(&obs).unwrap(),
            "value at {obs:?}"
        );
    }
}

#[test]
fn a_loaded_policy_with_observation_normalisation_acts_as_the_trained_one() {
    // as `greentime train` trains by default: observations and rewards normalised
    let inputs = Inputs::default_for(DaySpec::AverageWeekday, 1.0, 3600);
    let dir = tempfile::tempdir().unwrap();
    let mut s = spec(&inputs, RewardForm::PerSecond, 256, 128, dir.path());
    s.ppo.normalize_obs = true;
    s.ppo.normalize_reward = true;
    let outcome = train(&s).unwrap();
    assert!(outcome.policy.obs_normalizer().is_some());
    let (loaded, _) = load_policy(dir.path(), &inputs).unwrap();
    assert_acts_as(&loaded, &outcome.policy);
}

#[test]
fn a_policy_for_another_scenario_or_a_damaged_file_is_refused() {
    let inputs = Inputs::default_for(DaySpec::AverageWeekday, 1.0, 3600);
    let dir = tempfile::tempdir().unwrap();
    train(&spec(&inputs, RewardForm::Study, 1, 64, dir.path())).unwrap();
    // the same net with another signal plan: same observation size, other fingerprint
    let mut other = inputs.clone();
    other.scenario.signal.fixed_green_s = 31;
    let e = load_policy(dir.path(), &other)
        .expect_err("another scenario")
        .to_string();
    assert!(
        e.contains("trained on scenario") && e.contains("fingerprint"),
        "{e}"
    );
    // a truncated weights file is named in the error
    let w = dir.path().join("policy.safetensors");
    let bytes = std::fs::read(&w).unwrap();
    std::fs::write(&w, &bytes[..bytes.len() / 2]).unwrap();
    let e = format!(
        "{:#}",
        load_policy(dir.path(), &inputs).expect_err("truncated")
    );
    assert!(e.contains("policy.safetensors"), "{e}");
}
