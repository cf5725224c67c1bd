//! The recipe of `train --preset best`, the best learned controller found (`docs/lookahead.md`):
//! the extend task observing the approach bins, cloned from gap-actuation (2 s), then
//! cost-sensitive DAgger from the sampled second-by-second lookahead with short fits, then a
//! short PPO fine-tune; the DAgger iteration and then the PPO checkpoint with the least delay
//! on the validation seeds are kept. `train` and `reproduce` both train it from here.

use std::path::PathBuf;

use greentime_control::extend_mdp::ExtendFeatures;
use greentime_control::mdp::{RewardForm, RewardPreset};
use greentime_rl::PpoConfig;

use crate::dagger::Dagger;
use crate::policy_controller::ActionMode;
use crate::run::Inputs;
use crate::teacher::Imitation;
use crate::train::TrainSpec;

/// DAgger iterations of the preset (after the teacher's own).
pub const BEST_DAGGER_ITERATIONS: u32 = 3;

/// Passes over the labels per fit of the preset (short fits learn less of the labels' noise:
/// `docs/lookahead.md`).
pub const BEST_DAGGER_EPOCHS: usize = 3;

/// The preset's training run on `inputs` (scenario, demand, horizon), training seed `seed`,
/// written to `out`; no progress output (the caller sets `on_progress` and `progress`).
pub fn best(inputs: Inputs, seed: u64, out: PathBuf) -> TrainSpec {
    let d = Dagger::default();
    TrainSpec {
        inputs,
        // the extend task's reward is the network's halting: these name the manifest's defaults
        preset: RewardPreset::Full,
        form: RewardForm::Study,
        action: ActionMode::Extend {
            decision_interval_s: 1,
            features: ExtendFeatures::Approach,
        },
        imitate: Some(Imitation {
            max_gap_s: 2.0,
            days: 3,
            epochs: 20,
        }),
        dagger: Some(Dagger {
            iterations: BEST_DAGGER_ITERATIONS,
            epochs: BEST_DAGGER_EPOCHS,
            label_every: 2,
            max_gap_s: 2.0,
            continue_fit: false,
            validate: true,
            ..d
        }),
        // a short PPO fine-tune whose checkpoints compete on validation
        ppo: PpoConfig {
            total_timesteps: 65_536,
            n_envs: 2,
            n_steps: 4096,
            batch_size: 2048,
            learning_rate: 1e-4,
            log_std_init: -1.0,
            gamma: 0.99,
            seed,
            normalize_obs: true,
            normalize_reward: true,
            ..PpoConfig::default()
        },
        on_progress: None,
        out,
        checkpoint_every: 16_384,
        resume: false,
        progress: false,
    }
}
