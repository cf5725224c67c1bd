//! `train`: a PPO green-time controller trained on the native engine.

use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, ValueEnum};
use greentime_control::mdp::{RewardForm, RewardPreset};
use greentime_rl::PpoConfig;
use greentime_simulator::Metric;
use greentime_study::train::{TrainSpec, train};

use crate::inputs::ScenarioArgs;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PresetArg {
    Full,
    NoWaiting,
    NoQueue,
    None,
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
    /// Policy directory to write.
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long, value_enum, default_value = "full")]
    pub reward: PresetArg,
    #[arg(long, value_enum, default_value = "study")]
    pub reward_form: FormArg,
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
        if self.timesteps == 0 {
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
            total_timesteps: self.timesteps,
            seed: self.seed,
            n_envs: self.n_envs,
            normalize_obs: self.normalize_obs,
            normalize_reward: self.normalize_reward,
            ..PpoConfig::default()
        };
        let preset = match self.reward {
            PresetArg::Full => RewardPreset::Full,
            PresetArg::NoWaiting => RewardPreset::NoWaiting,
            PresetArg::NoQueue => RewardPreset::NoQueue,
            PresetArg::None => RewardPreset::None,
        };
        let form = match self.reward_form {
            FormArg::Study => RewardForm::Study,
            FormArg::PerSecond => RewardForm::PerSecond,
        };
        Ok(TrainSpec {
            inputs,
            preset,
            form,
            ppo,
            out: self.out.clone(),
            checkpoint_every: self.checkpoint_every,
            resume: self.resume,
            progress: true,
        })
    }
}

pub fn train_cmd(args: &TrainArgs) -> Result<()> {
    let spec = args.spec()?;
    let outcome = train(&spec)?;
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
    if let Some(d) = last {
        outln!("last episodes' delay {d:.2} s/veh")?;
    }
    outln!(
        "wrote {} (policy, train_log.csv, checkpoints/)",
        outcome.out.display()
    )?;
    Ok(())
}
