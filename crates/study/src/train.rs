//! Training a PPO green-time controller on the native engine.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use greentime_control::env::{RewardConfig, RewardForm, RewardPreset};
use greentime_rl::{
    Callback, CheckpointEvery, Control, Ppo, PpoConfig, RolloutLog, Timing, VecEnv,
    latest_checkpoint,
};
use greentime_simulator::Metric;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

use crate::run::Inputs;
use crate::traffic_env::TrafficEnv;

/// Everything a training run needs.
#[derive(Debug, Clone)]
pub struct TrainSpec {
    pub inputs: Inputs,
    pub preset: RewardPreset,
    pub form: RewardForm,
    pub ppo: PpoConfig,
    /// The policy directory (weights, manifest, logs; checkpoints under `checkpoints/`).
    pub out: PathBuf,
    /// Checkpoint every this many steps (0: only at the end).
    pub checkpoint_every: u64,
    /// Continue from the latest checkpoint in `out` if there is one.
    pub resume: bool,
    /// Show a progress bar.
    pub progress: bool,
}

/// What a training run returns (also written to `out`).
#[derive(Debug, Clone, Serialize)]
pub struct TrainOutcome {
    pub out: PathBuf,
    pub logs: Vec<RolloutLog>,
    pub timing: Timing,
    pub num_timesteps: u64,
}

/// The manifest metadata that ties a policy to its scenario, data and reward.
pub fn metadata(spec: &TrainSpec) -> serde_json::Value {
    let s = &spec.inputs.scenario;
    serde_json::json!({
        "greentime_version": env!("CARGO_PKG_VERSION"),
        "scenario": s.name,
        "scenario_fingerprint": s.fingerprint(),
        "counts": spec.inputs.counts.origin,
        "counts_fingerprint": spec.inputs.counts.fingerprint,
        "day": spec.inputs.day.to_string(),
        "scale": spec.inputs.scale,
        "horizon_s": spec.inputs.horizon_s,
        "reward_preset": spec.preset,
        "reward_form": spec.form,
        "reward": RewardConfig::preset(spec.preset, spec.form),
        "observation": format!(
            "{} lanes x (halting veh, waiting s) in link order {:?}, phase one-hot ({}), seconds since the phase's last green",
            s.controlled_lanes.len(),
            s.controlled_lane_ids(),
            s.signal.phases.len()
        ),
        "action": "one value in [-1, 1] mapped linearly to the green in [min_green_s, max_green_s]",
    })
}

const LOG_FILE: &str = "train_log.csv";

/// Writes the per-rollout CSV log and drives the progress bar.
struct Logger {
    csv: std::fs::File,
    bar: Option<ProgressBar>,
    recent_delay: Vec<f64>,
    recent_return: Vec<f64>,
    episodes: usize,
}

impl Callback for Logger {
    fn on_rollout_end(&mut self, ppo: &Ppo, log: &RolloutLog) -> greentime_rl::Result<Control> {
        let extra = |k: Metric| {
            log.extra
                .iter()
                .find(|(n, _)| n == k.name())
                .map(|(_, v)| *v)
        };
        let delay = extra(Metric::DelaySPerVeh);
        let fmt = |x: Option<f64>| x.map(|v| v.to_string()).unwrap_or_default();
        let line = format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            log.rollout,
            log.num_timesteps,
            log.mean_reward,
            log.episodes,
            fmt(log.ep_return_mean),
            log.update.policy_loss,
            log.update.value_loss,
            log.update.entropy,
            log.update.approx_kl,
            log.update.clip_fraction,
            log.update.explained_variance,
            log.update.std,
            fmt(delay),
            fmt(extra(Metric::MeanGreenS)),
        );
        self.csv
            .write_all(line.as_bytes())
            .map_err(|e| greentime_rl::RlError::Io {
                path: LOG_FILE.into(),
                source: e,
            })?;
        self.episodes += log.episodes;
        if let Some(d) = delay {
            self.recent_delay.push(d);
        }
        if let Some(r) = log.ep_return_mean {
            self.recent_return.push(r);
        }
        if let Some(bar) = &self.bar {
            let last = |v: &[f64]| {
                let tail = &v[v.len().saturating_sub(5)..];
                if tail.is_empty() {
                    f64::NAN
                } else {
                    tail.iter().sum::<f64>() / tail.len() as f64
                }
            };
            bar.set_position(ppo.num_timesteps());
            bar.set_message(format!(
                "episodes {} · recent return {:.1} · recent delay {:.2} s/veh",
                self.episodes,
                last(&self.recent_return),
                last(&self.recent_delay)
            ));
        }
        Ok(Control::Continue)
    }
}

/// Trains and saves the policy; returns the logs and the time split.
pub fn train(spec: &TrainSpec) -> Result<TrainOutcome> {
    spec.ppo.validate()?;
    if spec.ppo.total_timesteps == 0 {
        anyhow::bail!("total_timesteps is 0: nothing would be trained");
    }
    spec.inputs.check()?;
    crate::output::OutputDir::prepare(&spec.out, &[LOG_FILE, "timing.json"])?;
    let reward = RewardConfig::preset(spec.preset, spec.form);
    let envs: Vec<TrafficEnv> = (0..spec.ppo.n_envs)
        .map(|_| TrafficEnv::new(&spec.inputs, reward))
        .collect();
    let mut venv = VecEnv::new(envs, spec.ppo.seed)?;
    let obs_dim = venv.obs_dim();
    let checkpoints = spec.out.join("checkpoints");
    let resumed = if spec.resume {
        latest_checkpoint(&checkpoints)
    } else {
        None
    };
    let mut ppo = match &resumed {
        Some(dir) => {
            let (mut p, _) = Ppo::load(dir, Some(obs_dim))
                .with_context(|| format!("cannot resume from {}", dir.display()))?;
            p.set_total_timesteps(spec.ppo.total_timesteps);
            p
        }
        None => Ppo::new(spec.ppo.clone(), obs_dim)?,
    };
    let log_path = spec.out.join(LOG_FILE);
    let mut csv = std::fs::OpenOptions::new()
        .create(true)
        .append(resumed.is_some())
        .write(true)
        .truncate(resumed.is_none())
        .open(&log_path)
        .with_context(|| format!("cannot write {}", log_path.display()))?;
    if resumed.is_none() {
        writeln!(
            csv,
            "rollout,timesteps,mean_reward,episodes,episode_return,policy_loss,value_loss,entropy,approx_kl,clip_fraction,explained_variance,std,episode_delay_s_per_veh,episode_mean_green_s"
        )?;
    }
    let bar = spec.progress.then(|| {
        let b = ProgressBar::new(spec.ppo.total_timesteps).with_style(
            ProgressStyle::with_template(
                "train [{bar:30}] {pos}/{len} steps · {per_sec} · ETA {eta} · {msg}",
            )
            .expect("valid template"),
        );
        b.set_position(ppo.num_timesteps());
        b
    });
    let meta = metadata(spec);
    let logger = Logger {
        csv,
        bar: bar.clone(),
        recent_delay: Vec::new(),
        recent_return: Vec::new(),
        episodes: 0,
    };
    let every = if spec.checkpoint_every == 0 {
        u64::MAX
    } else {
        spec.checkpoint_every
    };
    let ckpt = CheckpointEvery::new(&checkpoints, every, meta.clone());
    let mut callbacks = greentime_rl::Both(logger, ckpt);
    let result = ppo.learn(&mut venv, &mut callbacks)?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    ppo.save(&spec.out, meta.clone())?;
    ppo.save(
        checkpoints.join(format!("step-{:012}", ppo.num_timesteps())),
        meta,
    )?;
    let outcome = TrainOutcome {
        out: spec.out.clone(),
        logs: result.logs,
        timing: result.timing,
        num_timesteps: result.num_timesteps,
    };
    crate::output::write_atomic(
        &spec.out.join("timing.json"),
        serde_json::to_string_pretty(&outcome.timing)?.as_bytes(),
    )?;
    Ok(outcome)
}

/// Reads a policy directory's training log (for figures).
pub fn read_log(dir: &Path) -> Result<Vec<(u64, Option<f64>)>> {
    let path = dir.join(LOG_FILE);
    let mut r =
        csv::Reader::from_path(&path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut out = Vec::new();
    for rec in r.records() {
        let rec = rec?;
        let steps: u64 = rec.get(1).unwrap_or("0").parse().unwrap_or(0);
        let delay = rec.get(12).and_then(|s| s.parse().ok());
        out.push((steps, delay));
    }
    Ok(out)
}
