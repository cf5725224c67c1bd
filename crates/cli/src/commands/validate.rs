//! `validate`: the native engine against SUMO on the same cases and seeds, side by side.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use greentime_scenario::DaySpec;
use greentime_simulator::{Metric, Metrics};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;

use greentime_study::output::{OutputDir, provenance};

use crate::args::{ControllerArgs, ControllerKind};
use crate::inputs::{ScenarioArgs, parse_seeds};
use crate::out;
use greentime_study::{Backend, mean_std, run_on};

#[derive(Debug, Clone, Args)]
pub struct ValidateArgs {
    /// Fewer cases (weekday ×1 only), two seeds and a 6-hour horizon.
    #[arg(long)]
    pub quick: bool,
    /// Evaluation seeds (default 0-4; --quick: 0-1).
    #[arg(long, value_parser = parse_seeds, allow_hyphen_values = true)]
    pub seeds: Option<std::vec::Vec<u64>>,
    /// Simulated seconds per run (default 24 h; --quick: 6 h).
    #[arg(long, value_parser = crate::inputs::parse_horizon, allow_hyphen_values = true)]
    pub horizon: Option<u32>,
    /// Scenario file (default: the embedded intersection).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Counts file (default: the embedded week).
    #[arg(long)]
    pub counts: Option<PathBuf>,
    /// Directory for validation.md and validation.csv.
    #[arg(long, default_value = "results/validate")]
    pub out: PathBuf,
    /// Path of the sumo binary.
    #[arg(long)]
    pub sumo_bin: Option<PathBuf>,
    /// Parallel runs (default: the number of cores).
    #[arg(long, value_parser = crate::inputs::parse_usize, allow_hyphen_values = true)]
    pub jobs: Option<usize>,
    /// Also validate the classical baselines (webster, max-pressure, gap-actuated) on every case.
    #[arg(long)]
    pub baselines: bool,
    /// A user's SUMO net (with `--routes`, `--tls`): validate on these files instead of the
    /// study's cases.
    #[arg(long)]
    pub net: Option<PathBuf>,
    /// The traffic light of `--net` / `--sumocfg`.
    #[arg(long)]
    pub tls: Option<String>,
    /// Route files (comma-separated) of a user's scenario.
    #[arg(long, value_delimiter = ',')]
    pub routes: Vec<PathBuf>,
    /// A user's SUMO configuration (net, route files, begin, end).
    #[arg(long, conflicts_with = "net")]
    pub sumocfg: Option<PathBuf>,
    /// Begin of the run on a user's files, s.
    #[arg(long)]
    pub begin: Option<u32>,
    /// End of the run on a user's files, s.
    #[arg(long)]
    pub end: Option<u32>,
    /// Every case of a suite: the sub-folders of DIR that hold a `run.sumocfg` (e.g.
    /// scenarios/suite), each validated as with `--sumocfg`.
    #[arg(long, conflicts_with_all = ["net", "sumocfg"])]
    pub suite: Option<PathBuf>,
    /// The controllers to validate on a user's files (default: the net's own program).
    #[arg(long, value_delimiter = ',')]
    pub controllers: Vec<ControllerKind>,
}

/// Each metric compared, with its relative tolerance.
pub const CHECKS: [(Metric, f64); 5] = [
    (Metric::DelaySPerVeh, 0.03),
    (Metric::QueueVeh, 0.03),
    (Metric::ThroughputVeh, 0.003),
    (Metric::Co2GPerVeh, 0.03),
    (Metric::FuelGPerVeh, 0.03),
];

#[derive(Debug, Clone)]
struct Case {
    controller: ControllerKind,
    day: String,
    scale: f64,
    /// A suite case's configuration (else the command line's files).
    sumocfg: Option<PathBuf>,
}

/// The `run.sumocfg` of every sub-folder of `dir`, sorted.
fn suite_cases(dir: &std::path::Path) -> Result<Vec<PathBuf>> {
    let mut out: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("--suite: cannot read {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path().join("run.sumocfg")))
        .filter(|p| p.is_file())
        .collect();
    out.sort();
    if out.is_empty() {
        anyhow::bail!(
            "--suite: {} has no sub-folder with a run.sumocfg",
            dir.display()
        );
    }
    Ok(out)
}

pub fn validate(args: &ValidateArgs) -> Result<()> {
    let seeds = args.seeds.clone().unwrap_or_else(|| {
        if args.quick {
            vec![0, 1]
        } else {
            (0..5).collect()
        }
    });
    let horizon = args
        .horizon
        .unwrap_or(if args.quick { 6 * 3600 } else { 86_400 });
    let mut cases = Vec::new();
    let user_files = args.net.is_some()
        || args.sumocfg.is_some()
        || !args.routes.is_empty()
        || args.suite.is_some();
    let configs: Vec<Option<PathBuf>> = match &args.suite {
        Some(dir) => suite_cases(dir)?.into_iter().map(Some).collect(),
        None => vec![args.sumocfg.clone()],
    };
    let controllers: &[ControllerKind] = if user_files {
        if args.controllers.is_empty() {
            &[ControllerKind::Program]
        } else {
            &args.controllers
        }
    } else if args.baselines {
        &[
            ControllerKind::Fixed,
            ControllerKind::Actuated,
            ControllerKind::Webster,
            ControllerKind::MaxPressure,
            ControllerKind::GapActuated,
        ]
    } else {
        &[ControllerKind::Fixed, ControllerKind::Actuated]
    };
    for &controller in controllers {
        if user_files {
            // (the day and scale of counts are not used with route files)
            for cfg in &configs {
                cases.push(Case {
                    controller,
                    day: "weekday".into(),
                    scale: 1.0,
                    sumocfg: cfg.clone(),
                });
            }
            continue;
        }
        let days: &[(&str, f64)] = if args.quick {
            &[("weekday", 1.0)]
        } else {
            &[
                ("weekday", 0.85),
                ("weekday", 1.0),
                ("weekday", 1.15),
                ("fri", 1.0),
                ("sat", 1.0),
            ]
        };
        for &(day, scale) in days {
            cases.push(Case {
                controller,
                day: day.into(),
                scale,
                sumocfg: None,
            });
        }
    }
    let jobs: Vec<(usize, Backend, u64)> = (0..cases.len())
        .flat_map(|c| {
            seeds
                .iter()
                .flat_map(move |&s| [Backend::Sumo, Backend::Native].map(|b| (c, b, s)))
        })
        .collect();
    if args.jobs == Some(0) {
        anyhow::bail!("--jobs 0: expected at least one parallel run (default: one per core)");
    }
    let threads = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, usize::from));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let bar = ProgressBar::new(jobs.len() as u64).with_style(
        ProgressStyle::with_template(
            "validate [{bar:40}] {pos}/{len} runs, {elapsed} elapsed, ETA {eta} {msg}",
        )
        .expect("valid template"),
    );
    let inputs_for = |case: &Case| {
        ScenarioArgs {
            scenario: args.scenario.clone(),
            counts: args.counts.clone(),
            day: case.day.to_string(),
            scale: case.scale,
            horizon,
            net: args.net.clone(),
            tls: args.tls.clone(),
            routes: args.routes.clone(),
            sumocfg: case.sumocfg.clone(),
            begin: args.begin,
            end: args.end,
            heavy_share: 0.0,
        }
        .load_quiet()
    };
    // fail early on bad inputs and an unwritable --out, before starting any simulator
    let out_dir = OutputDir::prepare(&args.out, &["validation.md", "validation.csv"])?;
    let mut first = None;
    for (i, c) in cases.iter().enumerate() {
        let inputs = inputs_for(c)?;
        if i == 0 {
            for w in &inputs.scenario.warnings {
                out::warn(w);
            }
            first = Some(inputs);
        }
        let _: DaySpec = c.day.parse()?;
    }
    let results: Vec<Result<(usize, Backend, u64, Metrics)>> = pool.install(|| {
        jobs.par_iter()
            .map(|&(c, backend, seed)| {
                let case = &cases[c];
                let inputs = inputs_for(case)?;
                let mut controller =
                    ControllerArgs::defaults(case.controller).build(&inputs, seed)?;
                let run = run_on(
                    backend,
                    args.sumo_bin.as_deref(),
                    &inputs,
                    controller.as_mut(),
                    seed,
                )
                .with_context(|| {
                    format!(
                        "{} {} ×{} seed {seed} on {backend}",
                        case.controller, case.day, case.scale
                    )
                })?;
                bar.inc(1);
                Ok((c, backend, seed, run.metrics))
            })
            .collect()
    });
    bar.finish_and_clear();
    let results: Vec<(usize, Backend, u64, Metrics)> =
        results.into_iter().collect::<Result<_>>()?;

    let mut md = String::new();
    let mut csv = csv::Writer::from_writer(Vec::new());
    csv.write_record([
        "controller",
        "day",
        "scale",
        "metric",
        "native_mean",
        "native_std",
        "sumo_mean",
        "sumo_std",
        "rel_diff",
        "tolerance",
        "result",
    ])?;
    let _ = writeln!(
        md,
        "# Native engine vs SUMO {}\n\nSeeds {:?}, horizon {} s; {}; tolerances: 3% delay, queue, CO2, fuel; 0.3% throughput.\ngreentime {}; scenario `{}` (fingerprint {}), demand {} (fingerprint {}).\n",
        greentime_sumo::SUMO_VERSION,
        seeds,
        horizon,
        if user_files {
            "both simulators get the same vehicles per seed (greentime draws the route files' random flows and distributions from the seed and hands SUMO the result)"
        } else {
            "both simulators get the same arrival times per seed (common random numbers)"
        },
        env!("CARGO_PKG_VERSION"),
        first.as_ref().map_or("", |i| i.scenario.name.as_str()),
        first
            .as_ref()
            .map(|i| i.scenario.fingerprint())
            .unwrap_or_default(),
        first.as_ref().map_or(String::new(), |i| i.demand_label()),
        first
            .as_ref()
            .map(|i| i
                .routes
                .as_ref()
                .map_or(i.counts.fingerprint.clone(), |r| r.fingerprint.clone()))
            .unwrap_or_default(),
    );
    let _ = writeln!(
        md,
        "| controller | day | metric | native mean ± std | SUMO mean ± std | diff | result |\n|---|---|---|---|---|---|---|"
    );
    let mut failures = 0;
    for (ci, case) in cases.iter().enumerate() {
        for (name, tol) in CHECKS {
            let of = |b: Backend| -> Vec<f64> {
                results
                    .iter()
                    .filter(|r| r.0 == ci && r.1 == b)
                    .map(|r| name.of(&r.3))
                    .collect()
            };
            let (nm, ns) = mean_std(&of(Backend::Native));
            let (sm, ss) = mean_std(&of(Backend::Sumo));
            let rel = if sm != 0.0 { (nm - sm) / sm } else { 0.0 };
            let pass = rel.abs() <= tol;
            failures += usize::from(!pass);
            let day = if user_files {
                inputs_for(case)
                    .map(|i| i.demand_label())
                    .unwrap_or_default()
            } else {
                format!("{} ×{}", case.day, case.scale)
            };
            let verdict = if pass { "PASS" } else { "FAIL" };
            let _ = writeln!(
                md,
                "| {} | {day} | {name} | {nm:.3} ± {ns:.3} | {sm:.3} ± {ss:.3} | {:+.2}% | {verdict} |",
                case.controller,
                rel * 100.0
            );
            csv.write_record([
                case.controller.to_string(),
                if user_files {
                    day.clone()
                } else {
                    case.day.to_string()
                },
                case.scale.to_string(),
                name.to_string(),
                nm.to_string(),
                ns.to_string(),
                sm.to_string(),
                ss.to_string(),
                rel.to_string(),
                tol.to_string(),
                verdict.to_string(),
            ])?;
        }
    }
    let _ = writeln!(
        md,
        "\n{} of {} checks pass.",
        CHECKS.len() * cases.len() - failures,
        CHECKS.len() * cases.len()
    );
    let mut provenance = provenance(
        "validate",
        first.as_ref(),
        serde_json::json!({
            "cases": cases.iter().map(|c| format!("{} {} ×{}", c.controller, c.day, c.scale)).collect::<Vec<_>>(),
            "backends": [Backend::Native, Backend::Sumo],
            "sumo_version": greentime_sumo::SUMO_VERSION,
            "seeds": seeds,
        }),
    );
    // the cases have their own days and scales
    if let Some(p) = provenance.as_object_mut() {
        p.remove("day");
        p.remove("scale");
    }
    out_dir.write_all(
        &[
            ("validation.md", md.clone().into_bytes()),
            ("validation.csv", csv.into_inner()?),
        ],
        &provenance,
    )?;
    out::print(&md)?;
    outln!(
        "wrote {}/validation.md and validation.csv",
        args.out.display()
    )?;
    if failures > 0 {
        anyhow::bail!("{failures} checks FAIL");
    }
    Ok(())
}
