//! `simulate` and `tune-actuated`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use greentime_control::{Actuated, Controller, DayRun, FixedTime};
use greentime_simulator::Metrics;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;

use crate::inputs::{ScenarioArgs, parse_seeds};
pub use greentime_study::{Backend, Inputs, mean_std, run_on};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ControllerKind {
    /// Fixed-time plan (`--green`).
    Fixed,
    /// The study's queue-proportional rule, Eq. 2 (`--threshold`).
    Actuated,
    /// A trained PPO policy (`--policy DIR`), deterministic actions.
    Policy,
}

/// Backend options shared by the commands.
#[derive(Debug, Clone, Args)]
pub struct BackendArgs {
    /// native (greentime's engine) or sumo (SUMO 1.28 over TraCI).
    #[arg(long, default_value = "native")]
    pub backend: Backend,
    /// Path of the sumo binary (default: SUMO_HOME, the eclipse-sumo Python package, PATH).
    #[arg(long)]
    pub sumo_bin: Option<PathBuf>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    Text,
    Json,
}

/// Options of the controllers.
#[derive(Debug, Clone, Args)]
pub struct ControllerArgs {
    #[arg(long, value_enum, default_value = "fixed")]
    pub controller: ControllerKind,
    /// Fixed-time green, s (default: the scenario's fixed_green_s, 30 s).
    #[arg(long)]
    pub green: Option<f64>,
    /// Policy directory written by `train` (for `--controller policy`).
    #[arg(long)]
    pub policy: Option<PathBuf>,
    /// Actuated threshold T, halting vehicles.
    #[arg(long, default_value_t = 50.0, allow_negative_numbers = true)]
    pub threshold: f64,
}

impl ControllerArgs {
    pub fn build(&self, inputs: &Inputs) -> Result<Box<dyn Controller + Send>> {
        let plan = &inputs.scenario.signal;
        Ok(match self.controller {
            ControllerKind::Fixed => {
                let green_s = self.green.unwrap_or(f64::from(plan.fixed_green_s));
                let (lo, hi) = (f64::from(plan.min_green_s), f64::from(plan.max_green_s));
                if !(lo..=hi).contains(&green_s) {
                    anyhow::bail!(
                        "--green: {green_s} s lies outside the scenario's green bounds [{lo}, {hi}] s"
                    );
                }
                Box::new(FixedTime { green_s })
            }
            ControllerKind::Actuated => {
                if !(self.threshold.is_finite() && self.threshold > 0.0) {
                    anyhow::bail!(
                        "--threshold: {} is not a positive number of vehicles",
                        self.threshold
                    );
                }
                Box::new(Actuated {
                    threshold_veh: self.threshold,
                })
            }
            ControllerKind::Policy => {
                let Some(dir) = &self.policy else {
                    anyhow::bail!(
                        "--controller policy needs --policy DIR (a directory written by `greentime train`)"
                    );
                };
                let (policy, _) = greentime_study::evaluate::load_policy(dir, inputs)?;
                Box::new(greentime_study::PolicyController {
                    policy,
                    name: "ppo".into(),
                })
            }
        })
    }
}

#[derive(Debug, Clone, Args)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub inputs: ScenarioArgs,
    #[command(flatten)]
    pub controller: ControllerArgs,
    #[command(flatten)]
    pub backend: BackendArgs,
    /// Seed of the run's random streams (arrivals, speed factors, dawdling).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[arg(long, value_enum, default_value = "text")]
    pub format: Format,
    /// Also write metrics and the hourly series (CSV and JSON) into this directory.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Runs one day of `controller` on the native engine.
pub fn run_native(inputs: &Inputs, controller: &mut dyn Controller, seed: u64) -> Result<DayRun> {
    run_on(Backend::Native, None, inputs, controller, seed)
}

pub fn simulate(args: &SimulateArgs) -> Result<()> {
    let inputs = args.inputs.load()?;
    let mut controller = args.controller.build(&inputs)?;
    let b = &args.backend;
    let run = run_on(
        b.backend,
        b.sumo_bin.as_deref(),
        &inputs,
        controller.as_mut(),
        args.seed,
    )?;
    match args.format {
        Format::Json => println!("{}", serde_json::to_string(&run.metrics)?),
        Format::Text => print_metrics(
            &format!(
                "{} on {} ×{} seed {} ({} backend)",
                controller.name(),
                inputs.day,
                inputs.scale,
                args.seed,
                b.backend
            ),
            &run.metrics,
        ),
    }
    if let Some(dir) = &args.out {
        write_run(dir, &run)?;
        if args.format == Format::Text {
            println!("wrote {}", dir.display());
        }
    }
    Ok(())
}

fn print_metrics(title: &str, m: &Metrics) {
    println!("{title}");
    println!("  delay       {:>10.2} s/veh", m.delay_s_per_veh);
    println!("  queue       {:>10.2} veh", m.queue_veh);
    println!("  throughput  {:>10.0} veh", m.throughput_veh);
    println!("  CO2         {:>10.2} g/veh", m.co2_g_per_veh);
    println!("  fuel        {:>10.2} g/veh", m.fuel_g_per_veh);
    println!(
        "  mean green  {:>10.2} s ({} decisions)",
        m.mean_green_s, m.decisions
    );
    println!(
        "  simulated   {:>10.0} s in {:.3} s wall",
        m.sim_seconds, m.wall_seconds
    );
}

/// Writes `metrics.json`, `metrics.csv`, `hourly.csv`, `hourly.json`, `greens.csv`.
pub fn write_run(dir: &Path, run: &DayRun) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let w = |name: &str, text: String| -> Result<()> {
        let p = dir.join(name);
        std::fs::write(&p, text).with_context(|| format!("cannot write {}", p.display()))
    };
    w("metrics.json", serde_json::to_string_pretty(&run.metrics)?)?;
    w("hourly.json", serde_json::to_string_pretty(&run.hourly)?)?;
    let mut csv = csv::Writer::from_writer(Vec::new());
    csv.serialize(&run.metrics)?;
    w("metrics.csv", String::from_utf8(csv.into_inner()?)?)?;
    let mut csv = csv::Writer::from_writer(Vec::new());
    for h in &run.hourly {
        csv.serialize(h)?;
    }
    w("hourly.csv", String::from_utf8(csv.into_inner()?)?)?;
    let mut csv = csv::Writer::from_writer(Vec::new());
    for g in &run.greens {
        csv.serialize(g)?;
    }
    w("greens.csv", String::from_utf8(csv.into_inner()?)?)?;
    Ok(())
}

#[derive(Debug, Clone, Args)]
pub struct TuneArgs {
    #[command(flatten)]
    pub inputs: ScenarioArgs,
    /// Evaluation seeds, e.g. 0-4.
    #[arg(long, default_value = "0-4", value_parser = parse_seeds)]
    pub seeds: std::vec::Vec<u64>,
    /// Thresholds T to try, halting vehicles.
    #[arg(long, value_delimiter = ',', default_values_t = [10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 75.0, 100.0, 150.0, 200.0, 300.0, 500.0])]
    pub grid: Vec<f64>,
    /// Also write the table as CSV here.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// One row of the tuning table.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TuneRow {
    pub threshold_veh: f64,
    pub delay_s_per_veh: f64,
    pub delay_std: f64,
    pub queue_veh: f64,
    pub mean_green_s: f64,
}

pub fn tune_actuated(args: &TuneArgs) -> Result<()> {
    let inputs = args.inputs.load()?;
    if let Some(t) = args.grid.iter().find(|t| !(t.is_finite() && **t > 0.0)) {
        anyhow::bail!("--grid: {t} is not a positive threshold");
    }
    let jobs: Vec<(f64, u64)> = args
        .grid
        .iter()
        .flat_map(|&t| args.seeds.iter().map(move |&s| (t, s)))
        .collect();
    let bar = ProgressBar::new(jobs.len() as u64).with_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} runs, ETA {eta}")
            .expect("valid template"),
    );
    bar.set_message("tune-actuated");
    let results: Vec<Result<(f64, Metrics)>> = jobs
        .par_iter()
        .map(|&(t, seed)| {
            let r = run_native(&inputs, &mut Actuated { threshold_veh: t }, seed)
                .map(|r| (t, r.metrics));
            bar.inc(1);
            r
        })
        .collect();
    bar.finish_and_clear();
    let results: Vec<(f64, Metrics)> = results.into_iter().collect::<Result<_>>()?;
    let mut rows = Vec::new();
    for &t in &args.grid {
        let ms: Vec<&Metrics> = results
            .iter()
            .filter(|(x, _)| *x == t)
            .map(|(_, m)| m)
            .collect();
        let (delay, delay_std) =
            mean_std(&ms.iter().map(|m| m.delay_s_per_veh).collect::<Vec<_>>());
        let (queue, _) = mean_std(&ms.iter().map(|m| m.queue_veh).collect::<Vec<_>>());
        let (green, _) = mean_std(&ms.iter().map(|m| m.mean_green_s).collect::<Vec<_>>());
        rows.push(TuneRow {
            threshold_veh: t,
            delay_s_per_veh: delay,
            delay_std,
            queue_veh: queue,
            mean_green_s: green,
        });
    }
    println!(
        "actuated threshold search on {} ×{} ({} seeds, {} s)",
        inputs.day,
        inputs.scale,
        args.seeds.len(),
        inputs.horizon_s
    );
    println!(
        "{:>8} {:>16} {:>10} {:>12}",
        "T (veh)", "delay (s/veh)", "queue", "mean green"
    );
    for r in &rows {
        println!(
            "{:>8} {:>9.2} ± {:<5.2} {:>10.2} {:>12.2}",
            r.threshold_veh, r.delay_s_per_veh, r.delay_std, r.queue_veh, r.mean_green_s
        );
    }
    let best = rows
        .iter()
        .min_by(|a, b| a.delay_s_per_veh.total_cmp(&b.delay_s_per_veh))
        .expect("non-empty grid");
    println!(
        "best T = {} (delay {:.2} s/veh)",
        best.threshold_veh, best.delay_s_per_veh
    );
    if let Some(p) = &args.out {
        let mut w =
            csv::Writer::from_path(p).with_context(|| format!("cannot write {}", p.display()))?;
        for r in &rows {
            w.serialize(r)?;
        }
        w.flush()?;
    }
    Ok(())
}
