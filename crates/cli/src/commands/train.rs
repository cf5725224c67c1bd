//! `train`: a PPO green-time controller trained on the native engine.

use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, ValueEnum};
use greentime_control::extend_mdp::ExtendFeatures;
use greentime_control::mdp::{RewardForm, RewardPreset};
use greentime_rl::PpoConfig;
use greentime_simulator::Metric;
use greentime_study::dagger::Dagger;
use greentime_study::policy_controller::ActionMode;
use greentime_study::teacher::Imitation;
use greentime_study::train::{TrainSpec, train};

use crate::inputs::ScenarioArgs;
use crate::out;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PresetArg {
    Full,
    NoWaiting,
    NoQueue,
    None,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ActionArg {
    /// The green's duration at its start (the study's task).
    Duration,
    /// After the minimum green, hold or end it every `--decision-interval` seconds.
    Extend,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TrainPreset {
    /// The best learned controller found (docs/lookahead.md): the extend task observing the
    /// approach bins, warm-started by cloning gap-actuation (2 s), then cost-sensitive DAgger
    /// from the sampled lookahead and a short PPO fine-tune, the policy kept by validation
    /// delay.
    Best,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FeaturesArg {
    /// The detector readings (counts, detector gaps).
    Detectors,
    /// Those and each lane's moving vehicles by distance to the stop line (0–30, 30–60,
    /// 60–120, 120+ m).
    Approach,
    /// Those and the time of day.
    ApproachClock,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TeacherArg {
    /// Gap-based actuation with `--imitate-max-gap`.
    GapActuated,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FormArg {
    /// Eq. 1 once per decision, clipped; discount per decision (the study).
    Study,
    /// Penalties integrated over the interval's seconds; discount γ per second.
    PerSecond,
}

/// Options of `train`; every PPO hyperparameter defaults to [`PpoConfig::default`] (the study's
/// values), observation and reward normalisation on.
#[derive(Debug, Clone, Args)]
pub struct TrainArgs {
    #[command(flatten)]
    pub inputs: ScenarioArgs,
    /// A whole recipe: it sets the action mode, features, warm start, DAgger and PPO options
    /// (what is given for those is overridden; the scenario, demand, --seed and --out are kept).
    #[arg(long, value_enum)]
    pub preset: Option<TrainPreset>,
    /// Policy directory to write.
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long, value_enum, default_value = "full")]
    pub reward: PresetArg,
    #[arg(long, value_enum, default_value = "study")]
    pub reward_form: FormArg,
    /// What the policy decides: each green's duration (the study), or hold-or-end after the
    /// minimum (the extend task, whose reward is the network's halting; --reward and
    /// --reward-form are the duration task's).
    #[arg(long, value_enum, default_value = "duration")]
    pub action: ActionArg,
    /// The extend task: seconds between hold-or-end decisions.
    #[arg(long, default_value_t = 1, value_parser = crate::inputs::parse_u32, allow_hyphen_values = true)]
    pub decision_interval: u32,
    /// The extend task: what the observation holds.
    #[arg(long, value_enum, default_value = "detectors")]
    pub features: FeaturesArg,
    /// The extend task: warm-start by cloning a teacher's decisions before PPO.
    #[arg(long, value_enum)]
    pub imitate: Option<TeacherArg>,
    /// The teacher's max gap, s (the tuned value on the default weekday: tune-gap-actuated).
    #[arg(long, default_value_t = 2.0, allow_negative_numbers = true)]
    pub imitate_max_gap: f64,
    /// Days the teacher runs for the warm start.
    #[arg(long, default_value_t = 3, value_parser = crate::inputs::parse_u32, allow_hyphen_values = true)]
    pub imitate_days: u32,
    /// Passes over the teacher's decisions.
    #[arg(long, default_value_t = 20, value_parser = crate::inputs::parse_usize, allow_hyphen_values = true)]
    pub imitate_epochs: usize,
    /// The extend task: after the warm start, N iterations of cost-sensitive DAgger from the
    /// sampled second-by-second lookahead (its base: gap-actuation with --imitate-max-gap);
    /// --timesteps 0 then skips PPO.
    #[arg(long, value_parser = crate::inputs::parse_u32, allow_hyphen_values = true)]
    pub dagger: Option<u32>,
    /// Days per DAgger iteration.
    #[arg(long, default_value_t = Dagger::default().days, value_parser = crate::inputs::parse_u32, allow_hyphen_values = true)]
    pub dagger_days: u32,
    /// Futures the DAgger teacher prices each option against.
    #[arg(long, default_value_t = Dagger::default().futures, value_parser = crate::inputs::parse_u32, allow_hyphen_values = true)]
    pub dagger_futures: u32,
    /// The DAgger teacher's window, s.
    #[arg(long, default_value_t = Dagger::default().window_s, value_parser = crate::inputs::parse_u32, allow_hyphen_values = true)]
    pub dagger_window: u32,
    /// Passes over the aggregated DAgger data at each fit.
    #[arg(long, default_value_t = Dagger::default().epochs, value_parser = crate::inputs::parse_usize, allow_hyphen_values = true)]
    pub dagger_epochs: usize,
    /// On the student's DAgger days the teacher labels one decision in this many.
    #[arg(long, default_value_t = Dagger::default().label_every, value_parser = crate::inputs::parse_u32, allow_hyphen_values = true)]
    pub dagger_label_every: u32,
    /// Fit the last DAgger iteration's policy further instead of a fresh one each iteration.
    #[arg(long)]
    pub dagger_continue: bool,
    /// Keep the DAgger iteration with the least delay on validation seeds 100–104 (native).
    #[arg(long)]
    pub dagger_validate: bool,
    /// Cost difference (vehicle-seconds) that makes a DAgger label of ±1.
    #[arg(long, default_value_t = Dagger::default().scale_veh_s, allow_negative_numbers = true)]
    pub dagger_scale: f64,
    /// The DAgger teacher's price for the queues its window leaves: seconds of halting per
    /// vehicle halting at the window's end (0: none).
    #[arg(long, default_value_t = Dagger::default().terminal_s, allow_negative_numbers = true)]
    pub dagger_terminal: f64,
    #[arg(long, default_value_t = PpoConfig::default().seed, value_parser = crate::inputs::parse_seed, allow_hyphen_values = true)]
    pub seed: u64,
    #[arg(long, default_value_t = PpoConfig::default().total_timesteps, value_parser = crate::inputs::parse_u64, allow_hyphen_values = true)]
    pub timesteps: u64,
    #[arg(long, default_value_t = PpoConfig::default().n_envs, value_parser = crate::inputs::parse_usize, allow_hyphen_values = true)]
    pub n_envs: usize,
    #[arg(long, default_value_t = PpoConfig::default().learning_rate, allow_negative_numbers = true)]
    pub learning_rate: f64,
    #[arg(long, default_value_t = PpoConfig::default().n_steps, value_parser = crate::inputs::parse_usize, allow_hyphen_values = true)]
    pub n_steps: usize,
    #[arg(long, default_value_t = PpoConfig::default().batch_size, value_parser = crate::inputs::parse_usize, allow_hyphen_values = true)]
    pub batch_size: usize,
    #[arg(long, default_value_t = PpoConfig::default().n_epochs, value_parser = crate::inputs::parse_usize, allow_hyphen_values = true)]
    pub n_epochs: usize,
    #[arg(long, default_value_t = PpoConfig::default().gamma, allow_negative_numbers = true)]
    pub gamma: f64,
    #[arg(long, default_value_t = PpoConfig::default().gae_lambda, allow_negative_numbers = true)]
    pub gae_lambda: f64,
    #[arg(long, default_value_t = PpoConfig::default().clip_range, allow_negative_numbers = true)]
    pub clip_range: f64,
    #[arg(long, default_value_t = PpoConfig::default().ent_coef, allow_negative_numbers = true)]
    pub ent_coef: f64,
    #[arg(long, default_value_t = PpoConfig::default().vf_coef, allow_negative_numbers = true)]
    pub vf_coef: f64,
    #[arg(long, default_value_t = PpoConfig::default().max_grad_norm, allow_negative_numbers = true)]
    pub max_grad_norm: f64,
    /// Initial log standard deviation of the Gaussian policy (lower: less exploration, e.g.
    /// after a warm start).
    #[arg(long, default_value_t = PpoConfig::default().log_std_init, allow_negative_numbers = true)]
    pub log_std_init: f64,
    /// Running observation normalisation (VecNormalize), saved with the policy.
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub normalize_obs: bool,
    /// Reward scaling by the running std of the discounted return (VecNormalize).
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub normalize_reward: bool,
    /// Save a checkpoint every this many steps (0: only at the end).
    #[arg(long, default_value_t = 100_000, value_parser = crate::inputs::parse_u64, allow_hyphen_values = true)]
    pub checkpoint_every: u64,
    /// Continue from the latest checkpoint in --out.
    #[arg(long)]
    pub resume: bool,
}

impl TrainArgs {
    pub fn spec(&self) -> Result<TrainSpec> {
        match self.preset {
            // the recipe overrides the options it sets; the scenario, demand, --seed, --out and
            // the manifest's reward names are the caller's
            Some(TrainPreset::Best) => Ok(TrainSpec {
                preset: self.reward_preset(),
                form: self.reward_form(),
                on_progress: Some(progress_line),
                progress: true,
                ..greentime_study::preset::best(self.inputs.load()?, self.seed, self.out.clone())
            }),
            None => self.spec_of_options(),
        }
    }

    fn reward_preset(&self) -> RewardPreset {
        match self.reward {
            PresetArg::Full => RewardPreset::Full,
            PresetArg::NoWaiting => RewardPreset::NoWaiting,
            PresetArg::NoQueue => RewardPreset::NoQueue,
            PresetArg::None => RewardPreset::None,
        }
    }

    fn reward_form(&self) -> RewardForm {
        match self.reward_form {
            FormArg::Study => RewardForm::Study,
            FormArg::PerSecond => RewardForm::PerSecond,
        }
    }

    fn spec_of_options(&self) -> Result<TrainSpec> {
        if self.timesteps == 0 && self.dagger.is_none() {
            anyhow::bail!(
                "--timesteps 0: nothing would be trained; expected a positive number of decisions (the study: {})",
                PpoConfig::default().total_timesteps
            );
        }
        let inputs = self.inputs.load()?;
        let ppo = PpoConfig {
            learning_rate: self.learning_rate,
            n_steps: self.n_steps,
            batch_size: self.batch_size,
            n_epochs: self.n_epochs,
            gamma: self.gamma,
            gae_lambda: self.gae_lambda,
            clip_range: self.clip_range,
            ent_coef: self.ent_coef,
            vf_coef: self.vf_coef,
            max_grad_norm: self.max_grad_norm,
            log_std_init: self.log_std_init,
            total_timesteps: self.timesteps,
            seed: self.seed,
            n_envs: self.n_envs,
            normalize_obs: self.normalize_obs,
            normalize_reward: self.normalize_reward,
            ..PpoConfig::default()
        };
        let (preset, form) = (self.reward_preset(), self.reward_form());
        let action = match self.action {
            ActionArg::Duration => ActionMode::Duration,
            ActionArg::Extend => {
                if self.decision_interval == 0 {
                    anyhow::bail!(
                        "--decision-interval: 0 s; give 1 or more seconds between decisions"
                    );
                }
                ActionMode::Extend {
                    decision_interval_s: self.decision_interval,
                    features: match self.features {
                        FeaturesArg::Detectors => ExtendFeatures::Detectors,
                        FeaturesArg::Approach => ExtendFeatures::Approach,
                        FeaturesArg::ApproachClock => ExtendFeatures::ApproachClock,
                    },
                }
            }
        };
        let imitate = match self.imitate {
            None => None,
            Some(_) if action == ActionMode::Duration => {
                anyhow::bail!("--imitate warm-starts the extend task; add --action extend")
            }
            Some(TeacherArg::GapActuated) => {
                if !(self.imitate_max_gap.is_finite() && self.imitate_max_gap > 0.0) {
                    anyhow::bail!(
                        "--imitate-max-gap: {} is not a positive number of seconds",
                        self.imitate_max_gap
                    );
                }
                if self.imitate_days == 0 || self.imitate_epochs == 0 {
                    anyhow::bail!("--imitate-days and --imitate-epochs must be at least 1");
                }
                Some(Imitation {
                    max_gap_s: self.imitate_max_gap,
                    days: self.imitate_days,
                    epochs: self.imitate_epochs,
                })
            }
        };
        let dagger = match self.dagger {
            None => None,
            Some(_) if action == ActionMode::Duration => {
                anyhow::bail!("--dagger distils into the extend task; add --action extend")
            }
            Some(iterations) => Some(Dagger {
                iterations,
                days: self.dagger_days,
                futures: self.dagger_futures,
                window_s: self.dagger_window,
                max_gap_s: self.imitate_max_gap,
                scale_veh_s: self.dagger_scale,
                epochs: self.dagger_epochs,
                label_every: self.dagger_label_every,
                continue_fit: self.dagger_continue,
                validate: self.dagger_validate,
                terminal_s: self.dagger_terminal,
            }),
        };
        Ok(TrainSpec {
            dagger,
            on_progress: Some(progress_line),
            inputs,
            preset,
            form,
            ppo,
            action,
            imitate,
            out: self.out.clone(),
            checkpoint_every: self.checkpoint_every,
            resume: self.resume,
            progress: true,
        })
    }
}

/// A progress line of the training run (on stdout, like the summary).
fn progress_line(line: &str) {
    let _ = outln!("{line}");
}

pub fn train_cmd(args: &TrainArgs) -> Result<()> {
    let spec = args.spec()?;
    if let Some(TrainPreset::Best) = args.preset {
        let d = spec.dagger.unwrap_or_default();
        outln!(
            "preset best: the extend task observing the approach bins, cloned from gap-actuation (2 s), then {} iterations of cost-sensitive DAgger from the sampled lookahead ({} futures, {}-s window, {} days each, one student decision in {} labelled), then {} steps of PPO; the policy with the least validation delay kept",
            d.iterations + 1,
            d.futures,
            d.window_s,
            d.days,
            d.label_every,
            spec.ppo.total_timesteps
        )?;
    }
    let outcome = train(&spec)?;
    for w in &outcome.warnings {
        out::warn(w);
    }
    let t = outcome.timing;
    let last = outcome.logs.iter().rev().find_map(|l| {
        l.extra
            .iter()
            .find(|(k, _)| k == Metric::DelaySPerVeh.name())
            .map(|(_, v)| *v)
    });
    outln!(
        "trained {} steps in {:.1} s: simulation {:.1} s, policy during rollouts {:.1} s, learning {:.1} s",
        outcome.num_timesteps,
        t.total_s,
        t.env_s,
        t.rollout_policy_s,
        t.update_s
    )?;
    let split = outcome.split;
    outln!(
        "time split: teacher {:.1} s, fitting {:.1} s, PPO {:.1} s, selection {:.1} s; total {:.1} s",
        split.teacher_s,
        split.fitting_s,
        split.ppo_s,
        split.selection_s,
        split.total_s
    )?;
    if let Some(d) = last {
        outln!("last episodes' delay {d:.2} s/veh")?;
    }
    outln!(
        "wrote {} (policy, train_log.csv, checkpoints/)",
        outcome.out.display()
    )?;
    Ok(())
}
