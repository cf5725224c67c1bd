//! Validation-based selection: every checkpoint of the training runs is scored on the
//! validation seeds, the one with the least mean delay is picked (checked here against each
//! checkpoint run on its own), and validation seeds that overlap the evaluation seeds are refused.

use greentime_control::mdp::{RewardForm, RewardPreset};
use greentime_rl::PpoConfig;
use greentime_scenario::DaySpec;
use greentime_study::evaluate::load_controller;
use greentime_study::select::{checkpoints, select};
use greentime_study::train::{TrainSpec, train};
use greentime_study::{Backend, Inputs, run_on};

#[test]
fn selection_picks_the_checkpoint_with_the_least_validation_delay() {
    let inputs = Inputs::default_for(DaySpec::AverageWeekday, 1.15, 9 * 3600);
    let dir = tempfile::tempdir().unwrap();
    let mut runs = Vec::new();
    for seed in [1, 2] {
        let out = dir.path().join(format!("seed{seed}"));
        train(&TrainSpec {
            inputs: inputs.clone(),
            preset: RewardPreset::Full,
            form: RewardForm::PerSecond,
            ppo: PpoConfig {
                total_timesteps: 384,
                n_steps: 64,
                batch_size: 32,
                learning_rate: 3e-3,
                seed,
                ..PpoConfig::default()
            },
            action: Default::default(),
            imitate: None,
            dagger: None,
            on_progress: None,
            out: out.clone(),
            checkpoint_every: 128,
            resume: false,
            progress: false,
        })
        .unwrap();
        runs.push(out);
    }
    let validation = [100, 101];
    let sel = select(&runs, &inputs, &validation, &[0, 1, 2, 3, 4]).unwrap();
    let n: usize = runs.iter().map(|r| checkpoints(r).unwrap().len()).sum();
    assert_eq!(sel.scores.len(), n);
    assert!(n >= 6, "{n} checkpoints");
    // each score is its checkpoint's mean delay over the validation seeds, run on its own
    let mut own = Vec::new();
    for s in &sel.scores {
        let mut sum = 0.0;
        for &seed in &validation {
            let mut c = load_controller(&s.dir, &inputs, "c").unwrap();
            sum += run_on(Backend::Native, None, &inputs, &mut c, seed)
                .unwrap()
                .metrics
                .delay_s_per_veh;
        }
        let mean = sum / validation.len() as f64;
        assert!(
            (mean - s.delay_s_per_veh).abs() < 1e-9,
            "{}",
            s.dir.display()
        );
        own.push(mean);
    }
    let least = own.iter().copied().fold(f64::INFINITY, f64::min);
    assert_eq!(own[sel.best], least);
    // the checkpoints differ, so the choice means something
    assert!(own.iter().any(|&d| d > least + 0.05), "{own:?}");
    // the spread over training runs is each run's best
    for (run, best) in runs.iter().zip(&sel.best_per_run) {
        let run_best = sel
            .scores
            .iter()
            .filter(|s| &s.run == run)
            .map(|s| s.delay_s_per_veh)
            .fold(f64::INFINITY, f64::min);
        assert_eq!(*best, run_best);
    }
    let e = select(&runs, &inputs, &[4, 100], &[0, 1, 2, 3, 4]).unwrap_err();
    assert!(e.to_string().contains("also an evaluation seed"), "{e}");
}
