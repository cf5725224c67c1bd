//! Training a PPO green-time controller on the native engine.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use greentime_control::extend_mdp::{ExtendFeatures, GAP_CAP_S};
use greentime_control::mdp::{RewardConfig, RewardForm, RewardPreset};
use greentime_rl::{
    Callback, CheckpointEvery, Control, Policy, Ppo, PpoConfig, RolloutLog, Timing, VecEnv,
    latest_checkpoint,
};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

use crate::dagger::{Dagger, IterationLog, VALIDATION_SEEDS, distil};
use crate::evaluate::{any_seed, evaluate_controllers};
use crate::policy_controller::{ActionMode, PolicyController};
use crate::run::Backend;
use crate::run::Inputs;
use crate::teacher::{Imitation, teacher_decisions};
use crate::traffic_env::TrafficEnv;
use crate::train_log::{LOG_FILE, TrainLogRow};
use greentime_control::mdp::SignalTask;

/// Everything a training run needs.
#[derive(Debug, Clone)]
pub struct TrainSpec {
    /// The scenario, demand and horizon of the episodes.
    pub inputs: Inputs,
    /// Which penalties the reward has.
    pub preset: RewardPreset,
    /// How the reward integrates them (per decision or per second).
    pub form: RewardForm,
    /// The PPO hyperparameters.
    pub ppo: PpoConfig,
    /// What the policy's action decides.
    pub action: ActionMode,
    /// A warm start by behaviour cloning before PPO (extend task only).
    pub imitate: Option<Imitation>,
    /// Then cost-sensitive DAgger from the sampled lookahead (extend task only).
    pub dagger: Option<Dagger>,
    /// Where progress lines go (DAgger iterations), if anywhere.
    pub on_progress: Option<fn(&str)>,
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
    /// The policy directory written.
    pub out: PathBuf,
    /// One log per rollout of this run.
    pub logs: Vec<RolloutLog>,
    /// Where PPO's wall time went.
    pub timing: Timing,
    /// Where the whole run's wall time went.
    pub split: TrainSplit,
    /// One log per DAgger iteration.
    pub dagger: Vec<IterationLog>,
    /// Env steps done in total (resumes included).
    pub num_timesteps: u64,
    /// The trained policy as it is in memory (what `out` holds once loaded).
    #[serde(skip)]
    pub policy: Policy,
    /// What the run should warn its user about (e.g. the training delay worsened).
    pub warnings: Vec<String>,
}

/// Wall time of a training run by stage, s.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct TrainSplit {
    /// The teachers' days: gap-actuation's for the warm start, the lookahead's for DAgger.
    pub teacher_s: f64,
    /// Fitting the policy to the teachers' labels.
    pub fitting_s: f64,
    /// PPO.
    pub ppo_s: f64,
    /// Scoring the DAgger iterations and the PPO checkpoints on the validation seeds.
    pub selection_s: f64,
    /// The whole run.
    pub total_s: f64,
}

/// The manifest metadata that ties a policy to its scenario, data and reward.
pub fn metadata(spec: &TrainSpec) -> serde_json::Value {
    let s = &spec.inputs.scenario;
    let mut meta = serde_json::json!({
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
    });
    if let ActionMode::Extend { features, .. } = spec.action {
        // the study's task's manifests stay as they were: no action_mode means duration
        meta["action_mode"] = serde_json::to_value(spec.action).expect("serialisable");
        meta["observation"] = format!(
            "{} lanes x (halting veh, moving veh, seconds since the upstream detector saw a vehicle, capped at {} s) in link order {:?}; served lanes' halting, moving and shortest detector gap; the other lanes' halting; phase one-hot ({}); seconds into the green",
            s.controlled_lanes.len(),
            GAP_CAP_S,
            s.controlled_lane_ids(),
            s.signal.phases.len()
        )
        .into();
        if features != ExtendFeatures::Detectors {
            meta["observation"] = format!(
                "{}; then {} lanes x moving veh by the distance of their front to the stop line (bins with upper edges {:?} m, then beyond)",
                meta["observation"].as_str().unwrap_or_default(),
                s.controlled_lanes.len(),
                greentime_simulator::APPROACH_BIN_EDGES_M
            )
            .into();
        }
        if features == ExtendFeatures::ApproachClock {
            meta["observation"] = format!(
                "{}; then the time of day as (sin, cos) of 2π·t/86400 s",
                meta["observation"].as_str().unwrap_or_default()
            )
            .into();
        }
        meta["action"] =
            "one value: hold the green (positive) or end it, after its minimum and up to its maximum"
                .into();
        meta["reward"] = "minus the network's halting vehicle-seconds over the step, per controlled lane; discount per second".into();
        if let Some(imitation) = &spec.imitate {
            meta["imitation"] = serde_json::to_value(imitation).expect("serialisable");
        }
        if let Some(dagger) = &spec.dagger {
            meta["dagger"] = serde_json::to_value(dagger).expect("serialisable");
        }
    }
    meta
}

/// Mean delay of `ppo`'s policy (deterministic) on the validation seeds, native engine.
fn validation_delay(spec: &TrainSpec, ppo: &Ppo) -> Result<f64> {
    let controller = PolicyController {
        policy: ppo.policy()?,
        name: "candidate".into(),
        action: spec.action,
    };
    let runs = evaluate_controllers(
        &[(
            "candidate".into(),
            any_seed(move || {
                Box::new(controller.clone()) as Box<dyn greentime_control::Controller>
            }),
        )],
        &spec.inputs,
        &VALIDATION_SEEDS,
        Backend::Native,
        None,
        None,
    )?;
    Ok(runs[0].mean_delay_s())
}

/// The progress line of a DAgger iteration.
fn dagger_line(dagger: &Dagger, log: &IterationLog) -> String {
    format!(
        "dagger iteration {}/{}: {} day(s) driven by the {} at {:.2} s/veh, {} labels ({:.0}% hold), fit mse {:.3}; teacher {:.1} s, fit {:.1} s",
        log.iteration,
        dagger.iterations,
        dagger.days,
        if log.iteration == 0 {
            "teacher"
        } else {
            "student"
        },
        log.driver_delay_s_per_veh,
        log.samples,
        100.0 * log.hold_share,
        log.mse,
        log.teacher_s,
        log.fit_s
    )
}

/// Writes the per-rollout CSV log and drives the progress bar.
struct Logger {
    csv: csv::Writer<std::fs::File>,
    bar: Option<ProgressBar>,
    recent_delay: Vec<f64>,
    recent_return: Vec<f64>,
    episodes: usize,
}

impl Callback for Logger {
    fn on_rollout_end(&mut self, ppo: &Ppo, log: &RolloutLog) -> greentime_rl::Result<Control> {
        let row = TrainLogRow::of(log);
        // each row on disk as soon as its rollout ends
        self.csv
            .serialize(&row)
            .map_err(std::io::Error::other)
            .and_then(|()| self.csv.flush())
            .map_err(|e| greentime_rl::RlError::Io {
                path: LOG_FILE.into(),
                source: e,
            })?;
        let delay = row.episode_delay_s_per_veh;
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
    if spec.ppo.total_timesteps == 0 && spec.dagger.is_none() {
        anyhow::bail!("total_timesteps is 0: nothing would be trained");
    }
    spec.inputs.check()?;
    if (spec.imitate.is_some() || spec.dagger.is_some()) && spec.action == ActionMode::Duration {
        anyhow::bail!(
            "imitation warm-starts the extend task (a teacher's hold-or-end decisions); train with the extend action mode"
        );
    }
    crate::output::OutputDir::prepare(&spec.out, &[LOG_FILE, "timing.json"])?;
    let reward = RewardConfig::preset(spec.preset, spec.form);
    let n = spec.ppo.n_envs;
    match spec.action {
        ActionMode::Duration => train_on(
            spec,
            (0..n)
                .map(|_| TrafficEnv::new(&spec.inputs, reward))
                .collect(),
        ),
        ActionMode::Extend {
            decision_interval_s,
            features,
        } => train_on(
            spec,
            (0..n)
                .map(|_| TrafficEnv::extend(&spec.inputs, decision_interval_s, features))
                .collect(),
        ),
    }
}

/// [`train`] on the task's environments.
fn train_on<T: SignalTask>(spec: &TrainSpec, envs: Vec<TrafficEnv<T>>) -> Result<TrainOutcome> {
    let started = Instant::now();
    let mut split = TrainSplit::default();
    let mut dagger_logs = Vec::new();
    // the DAgger iteration kept by validation: (delay, iteration, its checkpoint)
    let mut dagger_best: Option<(f64, u32, PathBuf)> = None;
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
        None => {
            let features = match spec.action {
                ActionMode::Extend { features, .. } => features,
                ActionMode::Duration => ExtendFeatures::default(),
            };
            let warm = match &spec.imitate {
                Some(imitation) => {
                    let t = Instant::now();
                    let data = teacher_decisions(&spec.inputs, imitation, features)?;
                    split.teacher_s += t.elapsed().as_secs_f64();
                    Some((data, imitation.config()))
                }
                None => None,
            };
            // the warm start: a fresh policy, then the clone of gap-actuation
            let fitting_s = std::cell::Cell::new(0.0);
            let start = || -> Result<Ppo> {
                let t = Instant::now();
                let mut ppo = Ppo::new(spec.ppo.clone(), obs_dim)?;
                if let Some(((obs, actions), config)) = &warm {
                    ppo.imitate(obs, actions, *config)?;
                }
                fitting_s.set(fitting_s.get() + t.elapsed().as_secs_f64());
                Ok(ppo)
            };
            let ppo = match &spec.dagger {
                None => start()?,
                Some(dagger) => {
                    let meta = metadata(spec);
                    let checkpoints = &checkpoints;
                    // (validation delay, iteration, its checkpoint) of the best so far
                    let mut best: Option<(f64, u32, PathBuf)> = None;
                    let mut selection_s = 0.0;
                    let (mut ppo, logs) =
                        distil(&spec.inputs, features, dagger, &start, |log, ppo| {
                            let dir = checkpoints.join(format!("dagger-{:02}", log.iteration));
                            ppo.save(&dir, meta.clone())?;
                            let mut line = dagger_line(dagger, log);
                            if dagger.validate {
                                let t = Instant::now();
                                let delay = validation_delay(spec, ppo)?;
                                selection_s += t.elapsed().as_secs_f64();
                                line.push_str(&format!("; validation {delay:.3} s/veh"));
                                if best.as_ref().is_none_or(|b| delay < b.0) {
                                    best = Some((delay, log.iteration, dir));
                                }
                            }
                            if let Some(say) = spec.on_progress {
                                say(&line);
                            }
                            Ok(())
                        })?;
                    split.selection_s = selection_s;
                    dagger_best = best.clone();
                    if let Some((delay, iteration, dir)) = best {
                        if let Some(say) = spec.on_progress {
                            say(&format!(
                                "kept dagger iteration {iteration} (validation {delay:.3} s/veh on seeds {VALIDATION_SEEDS:?})"
                            ));
                        }
                        let (mut p, _) = Ppo::load(&dir, Some(obs_dim))?;
                        p.set_total_timesteps(spec.ppo.total_timesteps);
                        ppo = p;
                    }
                    for log in &logs {
                        split.teacher_s += log.teacher_s;
                        // (the fit's time includes the warm starts it made)
                        split.fitting_s += log.fit_s;
                    }
                    dagger_logs = logs;
                    ppo
                }
            };
            if spec.dagger.is_none() {
                split.fitting_s += fitting_s.get();
            }
            ppo
        }
    };
    let log_path = spec.out.join(LOG_FILE);
    let file = std::fs::OpenOptions::new()
        .create(true)
        .append(resumed.is_some())
        .write(true)
        .truncate(resumed.is_none())
        .open(&log_path)
        .with_context(|| format!("cannot write {}", log_path.display()))?;
    // a resumed log goes on under the header it has
    let csv = csv::WriterBuilder::new()
        .has_headers(resumed.is_none())
        .from_writer(file);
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
    let ppo_started = Instant::now();
    let result = if spec.ppo.total_timesteps > ppo.num_timesteps() {
        ppo.learn(&mut venv, &mut callbacks)?
    } else {
        greentime_rl::TrainResult {
            logs: Vec::new(),
            timing: Timing::default(),
            num_timesteps: ppo.num_timesteps(),
            stopped_by_callback: false,
        }
    };
    split.ppo_s = ppo_started.elapsed().as_secs_f64();
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let last = checkpoints.join(format!("step-{:012}", ppo.num_timesteps()));
    ppo.save(&last, meta.clone())?;
    if let Some((delay, iteration, dir)) = dagger_best.filter(|_| !result.logs.is_empty()) {
        // PPO fine-tuned the kept iteration: its checkpoints compete with it on validation
        let t = Instant::now();
        let (mut best_delay, mut best_dir) = (delay, dir);
        for (steps, dir) in crate::select::checkpoints(&spec.out)? {
            let (candidate, _) = Ppo::load(&dir, Some(obs_dim))?;
            let d = validation_delay(spec, &candidate)?;
            if let Some(say) = spec.on_progress {
                say(&format!(
                    "PPO checkpoint at {steps} steps: validation {d:.3} s/veh"
                ));
            }
            if d < best_delay {
                (best_delay, best_dir) = (d, dir);
            }
        }
        split.selection_s += t.elapsed().as_secs_f64();
        if let Some(say) = spec.on_progress {
            say(&format!(
                "kept {} (validation {best_delay:.3} s/veh; DAgger iteration {iteration}: {delay:.3})",
                best_dir.display()
            ));
        }
        if best_dir != last {
            let (kept, _) = Ppo::load(&best_dir, Some(obs_dim))?;
            ppo = kept;
        }
    }
    ppo.save(&spec.out, meta)?;
    let delays: Vec<(u64, f64)> = result
        .logs
        .iter()
        .filter_map(|l| {
            let d = l
                .extra
                .iter()
                .find(|(k, _)| k == greentime_simulator::Metric::DelaySPerVeh.name())?;
            Some((l.num_timesteps, d.1))
        })
        .collect();
    let outcome = TrainOutcome {
        warnings: worsening(&delays).into_iter().collect(),
        out: spec.out.clone(),
        logs: result.logs,
        timing: result.timing,
        split: TrainSplit {
            total_s: started.elapsed().as_secs_f64(),
            ..split
        },
        dagger: dagger_logs,
        num_timesteps: result.num_timesteps,
        policy: ppo.policy()?,
    };
    crate::output::write_atomic(
        &spec.out.join("timing.json"),
        serde_json::to_string_pretty(&outcome.timing)?.as_bytes(),
    )?;
    Ok(outcome)
}

/// Episodes averaged for [`worsening`]'s moving average.
pub const WORSENING_WINDOW: usize = 5;
/// How much worse than its best the moving average may end before [`worsening`] warns.
pub const WORSENING_TOLERANCE: f64 = 0.05;

/// A warning when the training episodes' delay (moving average over [`WORSENING_WINDOW`]
/// rollouts with episodes) ends more than [`WORSENING_TOLERANCE`] above the best it reached:
/// PPO can improve and then collapse with nothing in its losses showing it.
/// `delays`: (steps, mean episode delay) of each rollout that finished episodes.
pub fn worsening(delays: &[(u64, f64)]) -> Option<String> {
    if delays.len() < 2 * WORSENING_WINDOW {
        return None;
    }
    let averages: Vec<(u64, f64)> = delays
        .windows(WORSENING_WINDOW)
        .map(|w| {
            let mean = w.iter().map(|(_, d)| d).sum::<f64>() / w.len() as f64;
            (w[w.len() - 1].0, mean)
        })
        .collect();
    let &(best_steps, best) = averages
        .iter()
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .expect("non-empty");
    let &(last_steps, last) = averages.last().expect("non-empty");
    (last > best * (1.0 + WORSENING_TOLERANCE)).then(|| {
        format!(
            "the training delay worsened: {last:.2} s/veh at {last_steps} steps against {best:.2} at {best_steps} (moving averages over {WORSENING_WINDOW} rollouts); the last policy may not be the best — pick a checkpoint with `greentime select`"
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn worsening_warns_when_the_end_is_worse_than_the_best() {
        // improves from 40 to 26.5, then collapses to 35
        let mut d: Vec<(u64, f64)> = (0..10).map(|i| (i * 100, 40.0 - 1.5 * i as f64)).collect();
        assert!(worsening(&d).is_none(), "still improving");
        d.extend((10..20).map(|i| (i * 100, 35.0)));
        let w = worsening(&d).expect("a warning");
        assert!(w.contains("35.00 s/veh at 1900 steps"), "{w}");
        // the least moving average is the window ending at step 900:
        // (32.5 + 31 + 29.5 + 28 + 26.5) / 5 = 29.5
        assert!(w.contains("against 29.50 at 900"), "{w}");
        // within the tolerance: no warning
        let flat: Vec<(u64, f64)> = (0..12).map(|i| (i, 30.0 + (i % 2) as f64)).collect();
        assert!(worsening(&flat).is_none());
        // too few rollouts to tell
        assert!(worsening(&d[..9]).is_none());
    }
}
