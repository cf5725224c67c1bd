//! Cost-sensitive DAgger from the sampled second-by-second lookahead (`train --dagger N`): the
//! extend policy learns what holding a green is worth from a model-predictive teacher.
//!
//! Each iteration runs days on the native engine; a driver decides every hold-or-end, and at
//! each of its decisions the teacher — [`ExtendLookahead`] with sampled futures, its later
//! greens by gap-actuation — prices both options (`option_costs`). The label is the cost
//! difference, `clamp((cost of ending − cost of holding) / scale, −1, 1)`, the target of the
//! policy's mean action: the student learns how much holding is worth, not only which option
//! won (the teacher's choice is a noisy comparison of two averages over a few futures). The
//! teacher drives the first iteration's days, the student the later ones (DAgger: the states
//! labelled are the ones the student visits); the data of all iterations are aggregated and the
//! policy is fitted again after each.

use std::sync::Arc;
use std::time::Instant;

use anyhow::{Result, bail};
use greentime_control::extend_mdp::ExtendFeatures;
use greentime_control::{Controller, Decision, GapActuated, run_day};
use greentime_lookahead::{Arrivals, BaseFactory, ExtendLookahead, LookaheadConfig};
use greentime_rl::{ImitationConfig, Policy, Ppo};
use greentime_simulator::{Metric, Sensors, SimError};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::run::Inputs;

/// The DAgger days are seeded from here on, apart from the evaluation (0, 1, ...), validation
/// (100, ...) and behaviour-cloning teacher days.
pub const DAGGER_SEED_BASE: u64 = 2_000_000;

/// Settings of the distillation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Dagger {
    /// Iterations driven by the student, after the teacher's own (0: the teacher's only).
    pub iterations: u32,
    /// Days per iteration (run in parallel).
    pub days: u32,
    /// Futures the teacher prices each option against.
    pub futures: u32,
    /// The teacher's window, s.
    pub window_s: u32,
    /// Max gap of the teacher's base controller (gap-actuation), s.
    pub max_gap_s: f64,
    /// Cost difference that makes a label of ±1, vehicle-seconds.
    pub scale_veh_s: f64,
    /// Passes over the aggregated data at each fit.
    pub epochs: usize,
    /// The student's days: the teacher labels one decision in this many (the others it only
    /// follows), which spreads the teacher's time over more days.
    #[serde(default = "one")]
    pub label_every: u32,
    /// Fit the policy of the last iteration further on the aggregated data, instead of a fresh
    /// policy (the warm start's) on them.
    #[serde(default)]
    pub continue_fit: bool,
    /// Keep the iteration whose policy has the least delay on [`VALIDATION_SEEDS`] (native
    /// engine), instead of the last.
    #[serde(default)]
    pub validate: bool,
    /// The teacher's price for the queues its window leaves: seconds of halting per vehicle
    /// halting at the window's end ([`LookaheadConfig::terminal_s`]; 0: none).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub terminal_s: f64,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// The validation seeds of [`Dagger::validate`]: apart from the evaluation seeds (0–4), as
/// `greentime select`'s default.
pub const VALIDATION_SEEDS: [u64; 5] = [100, 101, 102, 103, 104];

fn one() -> u32 {
    1
}

impl Default for Dagger {
    fn default() -> Dagger {
        Dagger {
            iterations: 5,
            days: 2,
            futures: 8,
            window_s: 120,
            max_gap_s: 2.0,
            scale_veh_s: 20.0,
            epochs: 20,
            label_every: 1,
            continue_fit: false,
            validate: false,
            terminal_s: 0.0,
        }
    }
}

/// What one iteration did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct IterationLog {
    /// 0: the teacher drove; then the student.
    pub iteration: u32,
    /// Labelled decisions aggregated so far.
    pub samples: usize,
    /// Share of this iteration's labels that favour holding.
    pub hold_share: f64,
    /// Mean delay of this iteration's days under their driver, s/veh.
    pub driver_delay_s_per_veh: f64,
    /// The fit's last-pass mean squared error.
    pub mse: f64,
    /// Wall time of the labelled days, s.
    pub teacher_s: f64,
    /// Wall time of the fit, s.
    pub fit_s: f64,
}

/// Drives a day (the teacher itself, or a student policy) while the teacher labels every
/// decision.
struct Labeller {
    teacher: ExtendLookahead,
    student: Option<Policy>,
    features: ExtendFeatures,
    scale_veh_s: f64,
    label_every: u64,
    decisions: u64,
    obs: Vec<f32>,
    labels: Vec<f32>,
    error: Option<SimError>,
}

impl Labeller {
    fn label(&mut self, d: &Decision<'_>) -> Result<bool, SimError> {
        let obs = self.features.observe(d);
        self.decisions += 1;
        let costs = if self.student.is_none() || self.decisions.is_multiple_of(self.label_every) {
            Some(self.teacher.option_costs(d)?)
        } else {
            None
        };
        let act = match (&self.student, costs) {
            // a policy that fails on a well-sized observation ends the green (the safe answer)
            (Some(p), _) => p.act_deterministic(&obs).is_ok_and(|a| a[0] > 0.0),
            (None, Some((end, hold))) => hold < end,
            (None, None) => unreachable!("the teacher labels each decision it drives"),
        };
        self.teacher.follow(act)?;
        if let Some((end, hold)) = costs {
            self.obs.extend(obs);
            self.labels
                .push(((end - hold) / self.scale_veh_s).clamp(-1.0, 1.0) as f32);
        }
        Ok(act)
    }
}

impl Controller for Labeller {
    fn name(&self) -> String {
        "dagger".into()
    }

    fn green_s(&mut self, d: &Decision<'_>) -> f64 {
        self.teacher.green_s(d)
    }

    fn extend(&mut self, d: &Decision<'_>) -> bool {
        if self.error.is_some() {
            return false;
        }
        self.label(d).unwrap_or_else(|e| {
            self.error = Some(e);
            false
        })
    }

    fn sensors(&self) -> Sensors {
        self.features.sensors()
    }
}

/// One labelled day with `seed`: observations (row-major), labels and the driver's delay.
fn label_day(
    inputs: &Inputs,
    dagger: &Dagger,
    features: ExtendFeatures,
    student: Option<&Policy>,
    seed: u64,
) -> Result<(Vec<f32>, Vec<f32>, f64)> {
    let max_gap_s = dagger.max_gap_s;
    let base: BaseFactory = Arc::new(move || Box::new(GapActuated { max_gap_s }));
    let config = LookaheadConfig {
        arrivals: Arrivals::Sampled {
            futures: dagger.futures,
            seed: 0,
        },
        horizon_s: Some(dagger.window_s),
        terminal_s: dagger.terminal_s,
        ..LookaheadConfig::default()
    };
    let mut labeller = Labeller {
        teacher: crate::lookahead::extend_lookahead(inputs, seed, base, config)?,
        student: student.cloned(),
        features,
        scale_veh_s: dagger.scale_veh_s,
        label_every: u64::from(dagger.label_every.max(1)),
        decisions: 0,
        obs: Vec::new(),
        labels: Vec::new(),
        error: None,
    };
    let mut engine = inputs.engine(seed, features.sensors())?;
    let day = run_day(
        &mut engine,
        &inputs.scenario.signal,
        &mut labeller,
        inputs.horizon_s,
    )?;
    if let Some(e) = labeller.error {
        bail!("the DAgger teacher failed on the day with seed {seed}: {e}");
    }
    Ok((
        labeller.obs,
        labeller.labels,
        Metric::DelaySPerVeh.of(&day.metrics),
    ))
}

/// Distils the teacher into a policy (observing `features`) by cost-sensitive DAgger: `start`
/// gives the policy before any label (the warm start), `after` sees each iteration's log and
/// the policy fitted then (to report, or keep it). Returns the last policy and the logs.
pub fn distil(
    inputs: &Inputs,
    features: ExtendFeatures,
    dagger: &Dagger,
    start: &dyn Fn() -> Result<Ppo>,
    mut after: impl FnMut(&IterationLog, &Ppo) -> Result<()>,
) -> Result<(Ppo, Vec<IterationLog>)> {
    if dagger.days == 0 || dagger.futures == 0 || dagger.window_s == 0 || dagger.epochs == 0 {
        bail!("DAgger needs at least one day, future, second of window and epoch");
    }
    if !(dagger.max_gap_s.is_finite() && dagger.max_gap_s > 0.0) {
        bail!(
            "the DAgger teacher's max gap {} is not a positive number of seconds",
            dagger.max_gap_s
        );
    }
    if !(dagger.scale_veh_s.is_finite() && dagger.scale_veh_s > 0.0) {
        bail!(
            "the DAgger label scale {} is not a positive number of vehicle-seconds",
            dagger.scale_veh_s
        );
    }
    if !(dagger.terminal_s.is_finite() && dagger.terminal_s >= 0.0) {
        bail!(
            "the DAgger teacher's terminal price {} is not a number of seconds (0 or more)",
            dagger.terminal_s
        );
    }
    let (mut obs, mut labels) = (Vec::new(), Vec::new());
    let mut logs = Vec::new();
    let mut ppo = start()?;
    // a pool of its own (the global one is sized for candle: one thread), one day per core
    let cores = std::thread::available_parallelism().map_or(1, usize::from);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(cores.min(dagger.days as usize).max(1))
        .build()?;
    for iteration in 0..=dagger.iterations {
        let started = Instant::now();
        let student = if iteration == 0 {
            None
        } else {
            Some(ppo.policy()?)
        };
        let first = DAGGER_SEED_BASE + u64::from(iteration) * u64::from(dagger.days);
        let days: Vec<(Vec<f32>, Vec<f32>, f64)> = pool.install(|| {
            (0..u64::from(dagger.days))
                .into_par_iter()
                .map(|k| label_day(inputs, dagger, features, student.as_ref(), first + k))
                .collect::<Result<_>>()
        })?;
        let new_labels: usize = days.iter().map(|d| d.1.len()).sum();
        let holds = days.iter().flat_map(|d| &d.1).filter(|&&l| l > 0.0).count();
        let delay = days.iter().map(|d| d.2).sum::<f64>() / days.len() as f64;
        for (o, l, _) in days {
            obs.extend(o);
            labels.extend(l);
        }
        let teacher_s = started.elapsed().as_secs_f64();
        let fitting = Instant::now();
        if !dagger.continue_fit {
            ppo = start()?;
        }
        let mse = ppo.imitate(
            &obs,
            &labels,
            ImitationConfig {
                epochs: dagger.epochs,
                ..ImitationConfig::default()
            },
        )?;
        let log = IterationLog {
            iteration,
            samples: labels.len(),
            hold_share: holds as f64 / new_labels.max(1) as f64,
            driver_delay_s_per_veh: delay,
            mse,
            teacher_s,
            fit_s: fitting.elapsed().as_secs_f64(),
        };
        after(&log, &ppo)?;
        logs.push(log);
    }
    Ok((ppo, logs))
}
