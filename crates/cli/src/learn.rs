//! `train` and `evaluate`: the PPO green-time controller.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, ValueEnum};
use greentime_control::env::{RewardForm, RewardPreset};
use greentime_rl::PpoConfig;
use greentime_simulator::Metric;
use greentime_study::evaluate::{evaluate, load_policy, summary};
use greentime_study::output::{OutputDir, check_file, provenance};
use greentime_study::train::{TrainSpec, train};

use crate::inputs::{ScenarioArgs, parse_seeds};
use crate::out;
use crate::simulate::{BackendArgs, Format};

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

#[derive(Debug, Clone, Args)]
pub struct EvaluateArgs {
    #[command(flatten)]
    pub inputs: ScenarioArgs,
    /// Policy directory written by `train`.
    #[arg(long)]
    pub policy: PathBuf,
    #[arg(long, default_value = "0-4", value_parser = parse_seeds, allow_hyphen_values = true)]
    pub seeds: std::vec::Vec<u64>,
    #[command(flatten)]
    pub backend: BackendArgs,
    /// Actuated baseline threshold T.
    #[arg(long, default_value_t = 50.0, allow_negative_numbers = true)]
    pub threshold: f64,
    #[arg(long, value_enum, default_value = "text")]
    pub format: Format,
    /// Also write evaluation.json and evaluation.csv here.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn evaluate_cmd(args: &EvaluateArgs) -> Result<()> {
    if !(args.threshold.is_finite() && args.threshold > 0.0) {
        anyhow::bail!(
            "--threshold: {} is not a positive number of vehicles",
            args.threshold
        );
    }
    let inputs = args.inputs.load()?;
    let (policy, manifest) = load_policy(&args.policy, &inputs)?;
    let out = args
        .out
        .as_deref()
        .map(|d| OutputDir::prepare(d, &["evaluation.json", "evaluation.csv"]))
        .transpose()?;
    let b = &args.backend;
    let results = evaluate(
        Some((&policy, "policy")),
        &inputs,
        &args.seeds,
        b.backend,
        b.sumo_bin.as_ref(),
        args.threshold,
    )?;
    let mut json = serde_json::Map::new();
    for r in &results {
        json.insert(
            r.controller.clone(),
            serde_json::Value::Object(summary(&r.runs)),
        );
    }
    let keys = [
        Metric::DelaySPerVeh,
        Metric::QueueVeh,
        Metric::ThroughputVeh,
        Metric::Co2GPerVeh,
        Metric::FuelGPerVeh,
        Metric::MeanGreenS,
    ];
    let mut table = format!(
        "{} on {}, seeds {:?}, {} backend\n{:<10}",
        args.policy.display(),
        inputs.demand_label(),
        args.seeds,
        b.backend,
        "controller"
    );
    for k in keys {
        let _ = write!(table, " {k:>22}");
    }
    table.push('\n');
    let mut csv = String::from("controller,metric,mean,std\n");
    for r in &results {
        let s = summary(&r.runs);
        let _ = write!(table, "{:<10}", r.controller);
        for k in keys {
            let (m, sd) = (
                s[k.name()].as_f64().unwrap_or(f64::NAN),
                s[&format!("{k}_std")].as_f64().unwrap_or(f64::NAN),
            );
            let _ = write!(table, " {:>14.2} ± {:<5.2}", m, sd);
            let _ = writeln!(csv, "{},{k},{m},{sd}", r.controller);
        }
        table.push('\n');
    }
    let json = serde_json::Value::Object(json);
    match args.format {
        Format::Json => outln!("{}", serde_json::to_string(&json)?)?,
        Format::Text => out::print(&table)?,
    }
    if let Some(out) = &out {
        let provenance = provenance(
            "evaluate",
            Some(&inputs),
            serde_json::json!({
                "controllers": results.iter().map(|r| r.controller.clone()).collect::<Vec<_>>(),
                "policy": args.policy,
                "policy_weights_fnv1a64": manifest.weights.fnv1a64,
                "actuated_threshold_veh": args.threshold,
                "backend": b.backend,
                "seeds": args.seeds,
            }),
        );
        let mut json = json;
        json["provenance"] = provenance.clone();
        out.write_all(
            &[
                ("evaluation.json", serde_json::to_vec_pretty(&json)?),
                ("evaluation.csv", csv.into_bytes()),
            ],
            &provenance,
        )?;
    }
    Ok(())
}

#[derive(Debug, Clone, Args)]
pub struct CurveArgs {
    /// Policy directories (their train_log.csv), one line each.
    #[arg(long = "policy", required = true)]
    pub policies: Vec<PathBuf>,
    /// SVG file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Baseline reference lines from fixed-time and actuated on the average weekday, seeds 0-4.
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub baselines: bool,
}

/// `learning-curve`: episode delay against training steps, as SVG.
pub fn curve_cmd(args: &CurveArgs) -> Result<()> {
    use greentime_study::figures::{Series, line_chart};
    check_file(&args.out)?;
    let mut series = Vec::new();
    for dir in &args.policies {
        let log = greentime_study::train_log::read_log(dir)?;
        let points = log
            .into_iter()
            .filter_map(|r| {
                r.episode_delay_s_per_veh
                    .map(|d| (r.timesteps as f64 / 1000.0, d))
            })
            .collect();
        let label = dir.file_name().map_or_else(
            || dir.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        series.push(Series { label, points });
    }
    let mut refs = Vec::new();
    if args.baselines {
        let inputs = greentime_study::Inputs::default_for(
            greentime_scenario::DaySpec::AverageWeekday,
            1.0,
            86_400,
        );
        let runs = evaluate(
            None,
            &inputs,
            &[0, 1, 2, 3, 4],
            greentime_study::Backend::Native,
            None,
            50.0,
        )?;
        for r in runs {
            let d = r.mean_delay_s();
            refs.push((format!("{} ({d:.1} s/veh)", r.controller), d));
        }
    }
    line_chart(
        &args.out,
        "PPO training: delay of each training episode",
        "training steps (thousands of decisions)",
        "episode delay (s/veh)",
        &series,
        &refs,
    )?;
    outln!("wrote {}", args.out.display())?;
    Ok(())
}

#[derive(Debug, Clone, Args)]
pub struct ReproduceArgs {
    /// Directory for the report, figures, data and policies.
    #[arg(long, default_value = "results")]
    pub out: PathBuf,
    /// The whole pipeline on a 2-h horizon with a few training steps (a smoke run).
    #[arg(long)]
    pub quick: bool,
    /// Trainings per policy, with seeds 0..N (the spread across training seeds is reported).
    #[arg(long, default_value_t = 1, value_parser = crate::inputs::parse_u64, allow_hyphen_values = true)]
    pub train_seeds: u64,
    #[arg(long, default_value = "0-4", value_parser = parse_seeds, allow_hyphen_values = true)]
    pub eval_seeds: std::vec::Vec<u64>,
    #[command(flatten)]
    pub backend: BackendArgs,
    /// Re-evaluate experiments 1 and 2 on SUMO and set them side by side.
    #[arg(long)]
    pub confirm_on_sumo: bool,
}

pub fn reproduce_cmd(args: &ReproduceArgs) -> Result<()> {
    let spec = greentime_study::reproduce::ReproduceSpec {
        out: args.out.clone(),
        quick: args.quick,
        train_seeds: args.train_seeds,
        eval_seeds: args.eval_seeds.clone(),
        backend: args.backend.backend,
        confirm_on_sumo: args.confirm_on_sumo,
        sumo_bin: args.backend.sumo_bin.clone(),
    };
    let report = greentime_study::reproduce::reproduce(&spec)?;
    outln!("wrote {}", report.display())?;
    Ok(())
}
