//! Evaluating a policy next to the fixed-time and actuated baselines on the same seeds.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use greentime_control::{Actuated, Controller, DayRun, FixedTime, GapActuated, MaxPressure};
use greentime_rl::{Manifest, Policy};
use greentime_simulator::{Metric, Metrics};
use indicatif::ProgressBar;
use serde::Serialize;
use serde_json::{Map, Value};

use crate::policy_controller::{ActionMode, PolicyController};
use crate::run::{Backend, Inputs, mean_std, run_on};

/// Loads a policy for `inputs`' scenario: the observation layout must fit, and the manifest
/// must name the same scenario (its fingerprint) or the load fails with the reason.
pub fn load_policy(dir: &Path, inputs: &Inputs) -> Result<(Policy, Manifest)> {
    let s = &inputs.scenario;
    let action = greentime_rl::read_manifest(dir)
        .ok()
        .map(|m| ActionMode::of_metadata(&m.metadata))
        .transpose()
        .with_context(|| format!("cannot load the policy in {}", dir.display()))?
        .unwrap_or_default();
    let dim = action.obs_dim(s);
    let (policy, manifest) = Policy::load(dir, Some(dim))
        .with_context(|| format!("cannot load the policy in {}", dir.display()))?;
    if let Some(fp) = manifest
        .metadata
        .get("scenario_fingerprint")
        .and_then(Value::as_str)
        && fp != s.fingerprint()
    {
        anyhow::bail!(
            "{}: the policy was trained on scenario `{}` (fingerprint {fp}), not on `{}` ({}); train a policy for this scenario",
            dir.display(),
            manifest
                .metadata
                .get("scenario")
                .and_then(Value::as_str)
                .unwrap_or("?"),
            s.name,
            s.fingerprint()
        );
    }
    Ok((policy, manifest))
}

/// Loads a policy as a controller named `name`, in the action mode it was trained for.
pub fn load_controller(dir: &Path, inputs: &Inputs, name: &str) -> Result<PolicyController> {
    let (policy, manifest) = load_policy(dir, inputs)?;
    Ok(PolicyController {
        policy,
        name: name.into(),
        action: ActionMode::of_metadata(&manifest.metadata)?,
    })
}

/// The metrics of one controller over the seeds.
#[derive(Debug, Clone, Serialize)]
pub struct ControllerRuns {
    /// The controller's table name.
    pub controller: String,
    /// One run per seed, in seed order.
    pub runs: Vec<DayRun>,
}

impl ControllerRuns {
    /// The mean delay over the runs, s/veh (what the tables rank controllers by).
    pub fn mean_delay_s(&self) -> f64 {
        mean_of(&self.runs, |m| m.delay_s_per_veh)
    }
}

/// Every [`Metric`] (`simulate`'s JSON keys) as its mean over the runs, plus `<key>_std`;
/// none with no runs.
pub fn summary(runs: &[DayRun]) -> Map<String, Value> {
    let mut out = Map::new();
    if runs.is_empty() {
        return out;
    }
    for m in Metric::ALL {
        // (a non-finite value has no JSON number: left out, as serialising a run drops it)
        let xs: Vec<f64> = runs
            .iter()
            .map(|r| m.of(&r.metrics))
            .filter(|x| x.is_finite())
            .collect();
        let (mean, std) = mean_std(&xs);
        out.insert(m.name().to_string(), Value::from(mean));
        out.insert(format!("{m}_std"), Value::from(std));
    }
    out
}

/// Mean of one metric over runs.
pub fn mean_of(runs: &[DayRun], f: impl Fn(&Metrics) -> f64) -> f64 {
    mean_std(&runs.iter().map(|r| f(&r.metrics)).collect::<Vec<_>>()).0
}

/// The name of the fixed-time baseline's runs in [`evaluate`]'s results.
pub const FIXED: &str = "fixed";

/// The name of the actuated baseline's runs (the study's T) in [`evaluate`]'s results.
pub const ACTUATED: &str = "actuated";

/// Runs `policy` (if any), fixed-time and actuated on `seeds`, runs in parallel.
pub fn evaluate(
    policy: Option<&PolicyController>,
    inputs: &Inputs,
    seeds: &[u64],
    backend: Backend,
    sumo_bin: Option<&PathBuf>,
    threshold_veh: f64,
) -> Result<Vec<ControllerRuns>> {
    let green_s = f64::from(inputs.scenario.signal.fixed_green_s);
    let mut controllers: Vec<NamedController> = Vec::new();
    if let Some(policy) = policy {
        let policy = policy.clone();
        controllers.push((
            policy.name.clone(),
            any_seed(move || Box::new(policy.clone())),
        ));
    }
    controllers.push((
        FIXED.into(),
        any_seed(move || Box::new(FixedTime { green_s })),
    ));
    controllers.push((
        ACTUATED.into(),
        any_seed(move || Box::new(Actuated { threshold_veh })),
    ));
    evaluate_controllers(&controllers, inputs, seeds, backend, sumo_bin, None)
}

/// A controller to evaluate: its table name and how to build a fresh one per run.
/// The factory is given the run's seed (a lookahead's twin is built for it).
pub type NamedController = (String, ControllerFactory);

/// Builds a fresh controller for the run with a given seed.
pub type ControllerFactory = Box<dyn Fn(u64) -> Result<Box<dyn Controller>> + Sync>;

/// A factory for a controller that is the same whatever the seed.
pub fn any_seed(make: impl Fn() -> Box<dyn Controller> + Sync + 'static) -> ControllerFactory {
    Box::new(move |_| Ok(make()))
}

/// Runs each of `controllers` on every seed on `backend`, in parallel across the cores,
/// advancing `progress` by one per run.
pub fn evaluate_controllers(
    controllers: &[NamedController],
    inputs: &Inputs,
    seeds: &[u64],
    backend: Backend,
    sumo_bin: Option<&PathBuf>,
    progress: Option<&ProgressBar>,
) -> Result<Vec<ControllerRuns>> {
    use rayon::prelude::*;
    let jobs: Vec<(usize, u64)> = (0..controllers.len())
        .flat_map(|c| seeds.iter().map(move |&s| (c, s)))
        .collect();
    // a pool of its own: the global one is sized for candle (one thread, see `main`)
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(std::thread::available_parallelism().map_or(1, usize::from))
        .build()?;
    let runs: Vec<Result<(usize, DayRun)>> = pool.install(|| {
        jobs.par_iter()
            .map(|&(c, seed)| {
                let (name, make) = &controllers[c];
                let run = run_on(
                    backend,
                    sumo_bin.map(PathBuf::as_path),
                    inputs,
                    make(seed)?.as_mut(),
                    seed,
                )
                .with_context(|| format!("{name} seed {seed} on {backend}"))?;
                if let Some(bar) = progress {
                    bar.inc(1);
                }
                Ok((c, run))
            })
            .collect()
    });
    let mut out: Vec<ControllerRuns> = controllers
        .iter()
        .map(|(n, _)| ControllerRuns {
            controller: n.clone(),
            runs: Vec::new(),
        })
        .collect();
    for r in runs {
        let (c, run) = r?;
        out[c].runs.push(run);
    }
    Ok(out)
}

/// A controller with one parameter tuned by grid search: a threshold T, or gap-actuation's
/// max gap.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ThresholdRule {
    /// The study's actuated rule (Eq. 2).
    Actuated,
    /// Max-pressure.
    MaxPressure,
    /// Gap-based actuation; its parameter is the max gap, s.
    GapActuated,
}

impl ThresholdRule {
    /// The rule's `--controller` name.
    pub fn name(self) -> &'static str {
        match self {
            ThresholdRule::Actuated => "actuated",
            ThresholdRule::MaxPressure => "max-pressure",
            ThresholdRule::GapActuated => "gap-actuated",
        }
    }

    /// The tuned parameter's column name, with its unit.
    pub fn parameter(self) -> &'static str {
        match self {
            ThresholdRule::Actuated | ThresholdRule::MaxPressure => "threshold_veh",
            ThresholdRule::GapActuated => "max_gap_s",
        }
    }

    /// The rule as a controller with its parameter (T, vehicles; or the max gap, s) = `value`.
    pub fn controller(self, value: f64) -> Box<dyn Controller> {
        match self {
            ThresholdRule::Actuated => Box::new(Actuated {
                threshold_veh: value,
            }),
            ThresholdRule::MaxPressure => Box::new(MaxPressure {
                threshold_veh: value,
            }),
            ThresholdRule::GapActuated => Box::new(GapActuated { max_gap_s: value }),
        }
    }
}

/// Runs `rule` with every threshold of `grid` on every seed on the native engine; one
/// [`ControllerRuns`] per threshold, in grid order.
pub fn grid_search(
    rule: ThresholdRule,
    grid: &[f64],
    inputs: &Inputs,
    seeds: &[u64],
    progress: Option<&ProgressBar>,
) -> Result<Vec<ControllerRuns>> {
    let controllers: Vec<NamedController> = grid
        .iter()
        .map(|&t| -> NamedController { (t.to_string(), any_seed(move || rule.controller(t))) })
        .collect();
    evaluate_controllers(&controllers, inputs, seeds, Backend::Native, None, progress)
}

/// The threshold of `grid` with the lowest mean delay in `runs` (as [`grid_search`] returns).
pub fn best_threshold(grid: &[f64], runs: &[ControllerRuns]) -> f64 {
    let (t, _) = grid
        .iter()
        .zip(runs)
        .min_by(|a, b| a.1.mean_delay_s().total_cmp(&b.1.mean_delay_s()))
        .expect("a non-empty grid");
    *t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_metric_is_named_as_its_json_key() {
        let m = Metrics {
            delay_s_per_veh: 1.0,
            queue_veh: 2.0,
            throughput_veh: 3.0,
            co2_g_per_veh: 4.0,
            fuel_g_per_veh: 5.0,
            mean_green_s: 6.0,
            decisions: 7.0,
            sim_seconds: 8.0,
            wall_seconds: 9.0,
        };
        let json = serde_json::to_value(&m).unwrap();
        let fields = json.as_object().unwrap();
        assert_eq!(fields.len(), Metric::ALL.len());
        for k in Metric::ALL {
            assert_eq!(serde_json::to_value(k).unwrap(), k.name());
            assert_eq!(
                serde_json::from_value::<Metric>(k.name().into()).unwrap(),
                k
            );
            assert_eq!(fields[k.name()], k.of(&m), "{k}");
        }
    }
}
