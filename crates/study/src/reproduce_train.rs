//! `reproduce`'s trainings: the study's PPO policies, each trained (or reused when an earlier
//! run trained it with the same configuration on the same scenario and data) for every
//! training seed, in parallel across the cores.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use greentime_control::mdp::{RewardForm, RewardPreset};
use greentime_rl::PpoConfig;
use greentime_scenario::DaySpec;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde_json::{Value, json};

use crate::output::write_atomic;
use crate::reproduce::ReproduceSpec;
use crate::run::Inputs;
use crate::train::{TrainSpec, train};

/// One policy to train.
#[derive(Debug, Clone)]
pub(crate) struct Job {
    pub(crate) name: &'static str,
    day: DaySpec,
    preset: RewardPreset,
    form: RewardForm,
    gamma: f64,
}

/// The policies the experiments need. PPO uses the per-second reward form, which trains the
/// better controller (`docs/ppo.md`); the study's form is trained too for experiment 1.
fn jobs() -> Vec<Job> {
    let ps = |name, day, preset| Job {
        name,
        day,
        preset,
        form: RewardForm::PerSecond,
        gamma: 0.998,
    };
    vec![
        ps("full", DaySpec::AverageWeekday, RewardPreset::Full),
        ps("weekday-mix", DaySpec::WeekdayMix, RewardPreset::Full),
        ps(
            "no-waiting",
            DaySpec::AverageWeekday,
            RewardPreset::NoWaiting,
        ),
        ps("no-queue", DaySpec::AverageWeekday, RewardPreset::NoQueue),
        ps("none", DaySpec::AverageWeekday, RewardPreset::None),
        Job {
            name: "study-form",
            day: DaySpec::AverageWeekday,
            preset: RewardPreset::Full,
            form: RewardForm::Study,
            gamma: 0.995,
        },
    ]
}

/// Trains (or reuses) every policy; returns their directories per job and training seed.
pub(crate) fn train_all(
    spec: &ReproduceSpec,
    base: &Inputs,
    stage_times: &mut Vec<(String, f64)>,
) -> Result<Vec<(Job, Vec<PathBuf>)>> {
    let t0 = Instant::now();
    let s = spec.settings();
    let mut work = Vec::new();
    for job in jobs() {
        for seed in 0..spec.train_seeds.max(1) {
            work.push((job.clone(), seed));
        }
    }
    let bar = ProgressBar::new(work.len() as u64).with_style(
        ProgressStyle::with_template(
            "reproduce: training [{bar:30}] {pos}/{len} policies · {elapsed} · ETA {eta} · {msg}",
        )
        .expect("valid template"),
    );
    // a pool of its own: the global one is sized for candle (one thread, see `main`)
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(std::thread::available_parallelism().map_or(1, usize::from))
        .build()?;
    let dirs: Vec<Result<PathBuf>> = pool.install(|| {
        work.par_iter()
            .map(|(job, seed)| {
                let dir = spec
                    .out
                    .join("policies")
                    .join(format!("{}-seed{seed}", job.name));
                let inputs = base.with_day(job.day, 1.0);
                let train_spec = TrainSpec {
                    inputs: Inputs {
                        horizon_s: s.horizon_s,
                        ..inputs
                    },
                    preset: job.preset,
                    form: job.form,
                    action: Default::default(),
                    imitate: None,
                    dagger: None,
                    on_progress: None,
                    ppo: PpoConfig {
                        total_timesteps: s.timesteps,
                        n_steps: s.n_steps,
                        batch_size: (s.n_steps / 2).max(1),
                        gamma: job.gamma,
                        seed: *seed,
                        // as `greentime train` does by default (docs/ppo.md)
                        normalize_obs: true,
                        normalize_reward: true,
                        ..PpoConfig::default()
                    },
                    out: dir.clone(),
                    checkpoint_every: 0,
                    resume: false,
                    progress: false,
                };
                // reuse a policy trained with the same configuration on the same scenario and data
                let wanted =
                    json!({"metadata": crate::train::metadata(&train_spec), "ppo": train_spec.ppo});
                let stamp = dir.join("reproduce-job.json");
                let reuse = std::fs::read_to_string(&stamp)
                    .ok()
                    .and_then(|t| serde_json::from_str::<Value>(&t).ok())
                    == Some(wanted.clone())
                    && dir.join("manifest.json").exists();
                if !reuse {
                    train(&train_spec)
                        .with_context(|| format!("training {} seed {seed}", job.name))?;
                    write_atomic(&stamp, serde_json::to_string_pretty(&wanted)?.as_bytes())?;
                }
                bar.inc(1);
                bar.set_message(format!(
                    "{} seed {seed}{}",
                    job.name,
                    if reuse { " (reused)" } else { "" }
                ));
                Ok(dir)
            })
            .collect()
    });
    bar.finish_and_clear();
    let dirs: Vec<PathBuf> = dirs.into_iter().collect::<Result<_>>()?;
    stage_times.push(("training".into(), t0.elapsed().as_secs_f64()));
    let n = spec.train_seeds.max(1) as usize;
    Ok(jobs()
        .into_iter()
        .enumerate()
        .map(|(i, j)| (j, dirs[i * n..(i + 1) * n].to_vec()))
        .collect())
}
