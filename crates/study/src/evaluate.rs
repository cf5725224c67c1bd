//! Evaluating a policy next to the fixed-time and actuated baselines on the same seeds.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use greentime_control::env::observation_dim;
use greentime_control::{Actuated, Controller, DayRun, FixedTime};
use greentime_rl::{Manifest, Policy};
use greentime_simulator::Metrics;
use serde::Serialize;
use serde_json::{Map, Value};

use crate::policy_controller::PolicyController;
use crate::run::{Backend, Inputs, mean_std, run_on};

/// Loads a policy for `inputs`' scenario: the observation layout must fit, and the manifest
/// must name the same scenario (its fingerprint) or the load fails with the reason.
pub fn load_policy(dir: &Path, inputs: &Inputs) -> Result<(Policy, Manifest)> {
    let s = &inputs.scenario;
    let dim = observation_dim(s.controlled_lanes.len(), s.signal.phases.len());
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

/// The metrics of one controller over the seeds.
#[derive(Debug, Clone, Serialize)]
pub struct ControllerRuns {
    pub controller: String,
    pub runs: Vec<DayRun>,
}

/// `simulate`'s JSON keys as means over the runs, plus `<key>_std`.
pub fn summary(runs: &[DayRun]) -> Map<String, Value> {
    let mut out = Map::new();
    let metrics: Vec<Value> = runs
        .iter()
        .map(|r| serde_json::to_value(&r.metrics).expect("plain numbers"))
        .collect();
    let keys: Vec<String> = metrics
        .first()
        .and_then(Value::as_object)
        .map(|o| o.keys().cloned().collect())
        .unwrap_or_default();
    for k in keys {
        let xs: Vec<f64> = metrics
            .iter()
            .filter_map(|m| m.get(&k).and_then(Value::as_f64))
            .collect();
        let (mean, std) = mean_std(&xs);
        out.insert(k.clone(), Value::from(mean));
        out.insert(format!("{k}_std"), Value::from(std));
    }
    out
}

/// Mean of one metric over runs.
pub fn mean_of(runs: &[DayRun], f: impl Fn(&Metrics) -> f64) -> f64 {
    mean_std(&runs.iter().map(|r| f(&r.metrics)).collect::<Vec<_>>()).0
}

/// Runs `policy` (if any), fixed-time and actuated on `seeds`, runs in parallel.
pub fn evaluate(
    policy: Option<(&Policy, &str)>,
    inputs: &Inputs,
    seeds: &[u64],
    backend: Backend,
    sumo_bin: Option<&PathBuf>,
    threshold_veh: f64,
) -> Result<Vec<ControllerRuns>> {
    use rayon::prelude::*;
    let fixed_green = f64::from(inputs.scenario.signal.fixed_green_s);
    let mut names: Vec<String> = Vec::new();
    if let Some((_, name)) = policy {
        names.push(name.to_string());
    }
    names.push("fixed".into());
    names.push("actuated".into());
    let policy = policy.map(|(p, _)| p.clone());
    let jobs: Vec<(usize, u64)> = (0..names.len())
        .flat_map(|c| seeds.iter().map(move |&s| (c, s)))
        .collect();
    // a pool of its own: the global one is sized for candle (one thread, see `main`)
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(std::thread::available_parallelism().map_or(1, usize::from))
        .build()?;
    let runs: Vec<Result<(usize, DayRun)>> = pool.install(|| {
        jobs.par_iter()
            .map(|&(c, seed)| {
                let name = &names[c];
                let mut controller: Box<dyn Controller> = match (c, &policy) {
                    (0, Some(p)) => Box::new(PolicyController {
                        policy: p.clone(),
                        name: name.clone(),
                    }),
                    _ if name == "fixed" => Box::new(FixedTime {
                        green_s: fixed_green,
                    }),
                    _ => Box::new(Actuated { threshold_veh }),
                };
                let run = run_on(
                    backend,
                    sumo_bin.map(PathBuf::as_path),
                    inputs,
                    controller.as_mut(),
                    seed,
                )
                .with_context(|| format!("{name} seed {seed} on {backend}"))?;
                Ok((c, run))
            })
            .collect()
    });
    let mut out: Vec<ControllerRuns> = names
        .iter()
        .map(|n| ControllerRuns {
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

/// A controller to evaluate: its table name and how to build a fresh one per run.
pub type NamedController = (String, Box<dyn Fn() -> Box<dyn Controller> + Sync>);

/// Runs each of `controllers` on every seed on `backend`, in parallel across the cores.
pub fn evaluate_controllers(
    controllers: &[NamedController],
    inputs: &Inputs,
    seeds: &[u64],
    backend: Backend,
    sumo_bin: Option<&PathBuf>,
) -> Result<Vec<ControllerRuns>> {
    use rayon::prelude::*;
    let jobs: Vec<(usize, u64)> = (0..controllers.len())
        .flat_map(|c| seeds.iter().map(move |&s| (c, s)))
        .collect();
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
                    make().as_mut(),
                    seed,
                )
                .with_context(|| format!("{name} seed {seed} on {backend}"))?;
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
