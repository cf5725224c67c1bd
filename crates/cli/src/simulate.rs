//! `simulate` and `tune-actuated`.

use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, ValueEnum};
use greentime_control::{
    Actuated, Controller, DayRun, FixedTime, GapActuated, MaxPressure, Program,
};
use greentime_simulator::Metrics;
use greentime_study::output::{OutputDir, check_file, provenance, write_file};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{Value, json};

use crate::inputs::{ScenarioArgs, parse_seeds};
use crate::out;
pub use greentime_study::evaluate::ThresholdRule;
use greentime_study::evaluate::grid_search;
pub use greentime_study::{Backend, Inputs, mean_std, run_on};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ControllerKind {
    /// Fixed-time plan (`--green`).
    Fixed,
    /// The signal program of the scenario (or of the net's `<tlLogic>`): each phase its own
    /// green, transitions and offset, as SUMO runs a static program.
    Program,
    /// The study's queue-proportional rule, Eq. 2 (`--threshold`).
    Actuated,
    /// A trained PPO policy (`--policy DIR`), deterministic actions.
    Policy,
    /// Hourly fixed-time plans from Webster's formula on the counts and measured saturation flows.
    Webster,
    /// Green from the phase's pressure: upstream halting − downstream vehicles (`--pressure-threshold`).
    MaxPressure,
    /// Gap-based actuation: minimum green, extended while detectors see headways under `--max-gap`.
    GapActuated,
}

impl std::fmt::Display for ControllerKind {
    /// The name `--controller` takes.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let name = self.to_possible_value().expect("no skipped kinds");
        f.write_str(name.get_name())
    }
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
    /// Max-pressure threshold T, vehicles of pressure for the longest green (tuned by
    /// `tune-max-pressure` on the default weekday).
    #[arg(long, default_value_t = DEFAULT_PRESSURE_THRESHOLD, allow_negative_numbers = true)]
    pub pressure_threshold: f64,
    /// Gap-actuated max gap, s: a headway at the detector shorter than this extends the green.
    #[arg(long, default_value_t = 3.0, allow_negative_numbers = true)]
    pub max_gap: f64,
}

/// `tune-max-pressure`'s best threshold on the default weekday, 5 seeds (see docs/baselines.md).
pub const DEFAULT_PRESSURE_THRESHOLD: f64 = 150.0;

fn positive(option: &str, value: f64, what: &str) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        anyhow::bail!("{option}: {value} is not a positive {what}")
    }
}

impl ControllerArgs {
    /// The options of `kind` with every other option at its command-line default (what
    /// `--controller <kind>` alone gives).
    pub fn defaults(kind: ControllerKind) -> ControllerArgs {
        #[derive(clap::Parser)]
        struct Only {
            #[command(flatten)]
            controller: ControllerArgs,
        }
        <Only as clap::Parser>::try_parse_from(["greentime", "--controller", &kind.to_string()])
            .expect("every controller kind parses with the defaults")
            .controller
    }

    /// The options the chosen controller uses (for provenance records).
    pub fn options(&self) -> Value {
        match self.controller {
            ControllerKind::Fixed => json!({"green_s": self.green}),
            ControllerKind::Actuated => json!({"threshold_veh": self.threshold}),
            ControllerKind::MaxPressure => {
                json!({"pressure_threshold_veh": self.pressure_threshold})
            }
            ControllerKind::GapActuated => json!({"max_gap_s": self.max_gap}),
            ControllerKind::Policy => json!({"policy": self.policy}),
            ControllerKind::Webster | ControllerKind::Program => json!({}),
        }
    }

    /// Options given for another controller than the one chosen are an error, not ignored.
    pub fn check_applicable(&self) -> Result<()> {
        if self.policy.is_some() && self.controller != ControllerKind::Policy {
            anyhow::bail!(
                "--policy is for --controller policy, not --controller {}; drop --policy or add --controller policy",
                self.controller
            );
        }
        if self.green.is_some() && self.controller != ControllerKind::Fixed {
            anyhow::bail!(
                "--green is for --controller fixed, not --controller {}; drop --green or add --controller fixed",
                self.controller
            );
        }
        Ok(())
    }

    pub fn build(&self, inputs: &Inputs) -> Result<Box<dyn Controller + Send>> {
        self.check_applicable()?;
        let plan = &inputs.scenario.signal;
        Ok(match self.controller {
            ControllerKind::Fixed => {
                let green_s = self.green.unwrap_or(f64::from(plan.fixed_green_s));
                if green_s.fract() != 0.0 {
                    anyhow::bail!(
                        "--green: {green_s} s is not a whole number of seconds; the simulation steps one second at a time (use {} or {})",
                        green_s.floor(),
                        green_s.ceil()
                    );
                }
                let (lo, hi) = plan.green_bounds_s();
                let (lo, hi) = (f64::from(lo), f64::from(hi));
                if !(lo..=hi).contains(&green_s) {
                    anyhow::bail!(
                        "--green: {green_s} s lies outside the scenario's green bounds [{lo}, {hi}] s"
                    );
                }
                Box::new(FixedTime { green_s })
            }
            ControllerKind::Program => Box::new(Program),
            ControllerKind::Actuated => Box::new(Actuated {
                threshold_veh: positive("--threshold", self.threshold, "number of vehicles")?,
            }),
            ControllerKind::Webster => Box::new(inputs.webster()?),
            ControllerKind::MaxPressure => Box::new(MaxPressure {
                threshold_veh: positive(
                    "--pressure-threshold",
                    self.pressure_threshold,
                    "number of vehicles",
                )?,
            }),
            ControllerKind::GapActuated => Box::new(GapActuated {
                max_gap_s: positive("--max-gap", self.max_gap, "number of seconds")?,
            }),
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
    #[arg(long, default_value_t = 0, value_parser = crate::inputs::parse_seed, allow_hyphen_values = true)]
    pub seed: u64,
    #[arg(long, value_enum, default_value = "text")]
    pub format: Format,
    /// Also write metrics and the hourly series (CSV and JSON) into this directory.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn simulate(args: &SimulateArgs) -> Result<()> {
    args.controller.check_applicable()?;
    let inputs = args.inputs.load()?;
    // a folder that cannot take the files fails now, not after the run
    let out = args
        .out
        .as_deref()
        .map(|d| OutputDir::prepare(d, &SIMULATE_FILES))
        .transpose()?;
    // Webster's plans are kept for `webster-plan.csv`
    let webster = (args.controller.controller == ControllerKind::Webster)
        .then(|| inputs.webster())
        .transpose()?;
    let mut controller: Box<dyn Controller + Send> = match &webster {
        Some(w) => Box::new(w.clone()),
        None => args.controller.build(&inputs)?,
    };
    let b = &args.backend;
    let run = run_on(
        b.backend,
        b.sumo_bin.as_deref(),
        &inputs,
        controller.as_mut(),
        args.seed,
    )?;
    match args.format {
        Format::Json => outln!("{}", serde_json::to_string(&run.metrics)?)?,
        Format::Text => print_metrics(
            &format!(
                "{} on {} seed {} ({} backend)",
                controller.name(),
                inputs.demand_label(),
                args.seed,
                b.backend
            ),
            &run.metrics,
        )?,
    }
    if let Some(out) = &out {
        let provenance = provenance(
            "simulate",
            Some(&inputs),
            json!({
                "controller": controller.name(),
                "controller_options": args.controller.options(),
                "backend": b.backend,
                "seed": args.seed,
            }),
        );
        let mut files = run_files(&run, &provenance)?;
        if let Some(webster) = &webster {
            files.push(("webster-plan.csv", webster_plan_csv(webster)?));
        }
        out.write_all(&files, &provenance)?;
        if args.format == Format::Text {
            outln!("wrote {}", out.path().display())?;
        }
    }
    Ok(())
}

/// Webster's hourly plans as CSV.
fn webster_plan_csv(webster: &greentime_control::Webster) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "hour",
        "flow_ratio_sum",
        "optimum_cycle_s",
        "cycle_s",
        "greens_s",
    ])?;
    for p in &webster.plans {
        let greens: Vec<String> = p.greens_s.iter().map(|g| format!("{g:.1}")).collect();
        w.write_record([
            p.hour.to_string(),
            format!("{:.3}", p.flow_ratio_sum),
            format!("{:.1}", p.optimum_cycle_s),
            format!("{:.1}", p.cycle_s),
            greens.join(" "),
        ])?;
    }
    Ok(w.into_inner()?)
}

fn print_metrics(title: &str, m: &Metrics) -> Result<()> {
    out::print(&format!(
        "{title}
  delay       {:>10.2} s/veh
  queue       {:>10.2} veh
  throughput  {:>10.0} veh
  CO2         {:>10.2} g/veh
  fuel        {:>10.2} g/veh
  mean green  {:>10.2} s ({} decisions)
  simulated   {:>10.0} s in {:.3} s wall
",
        m.delay_s_per_veh,
        m.queue_veh,
        m.throughput_veh,
        m.co2_g_per_veh,
        m.fuel_g_per_veh,
        m.mean_green_s,
        m.decisions,
        m.sim_seconds,
        m.wall_seconds
    ))
}

/// What `simulate --out` may write.
pub const SIMULATE_FILES: [&str; 6] = [
    "metrics.json",
    "metrics.csv",
    "hourly.json",
    "hourly.csv",
    "greens.csv",
    "webster-plan.csv",
];

/// The files of a run: `metrics.json` and `metrics.csv` (with the provenance: a `provenance`
/// object, columns after the metrics), `hourly.json`, `hourly.csv`, `greens.csv`.
pub fn run_files(run: &DayRun, provenance: &Value) -> Result<Vec<(&'static str, Vec<u8>)>> {
    let mut metrics = serde_json::to_value(&run.metrics)?;
    metrics["provenance"] = provenance.clone();
    let mut files = vec![
        ("metrics.json", serde_json::to_vec_pretty(&metrics)?),
        ("hourly.json", serde_json::to_vec_pretty(&run.hourly)?),
    ];
    // one row: the metrics, then every plain value of the provenance
    let mut header = Vec::new();
    let mut row = Vec::new();
    let cell = |v: &Value| match v {
        Value::String(s) => Some(s.clone()),
        Value::Number(n) => Some(n.to_string()),
        Value::Bool(b) => Some(b.to_string()),
        _ => None,
    };
    let plain = serde_json::to_value(&run.metrics)?;
    for (k, v) in plain.as_object().into_iter().flatten() {
        header.push(k.clone());
        row.push(cell(v).unwrap_or_default());
    }
    for (k, v) in provenance.as_object().into_iter().flatten() {
        if let Some(c) = cell(v) {
            header.push(k.clone());
            row.push(c);
        }
    }
    let mut csv = csv::Writer::from_writer(Vec::new());
    csv.write_record(&header)?;
    csv.write_record(&row)?;
    files.push(("metrics.csv", csv.into_inner()?));
    let mut csv = csv::Writer::from_writer(Vec::new());
    for h in &run.hourly {
        csv.serialize(h)?;
    }
    files.push(("hourly.csv", csv.into_inner()?));
    let mut csv = csv::Writer::from_writer(Vec::new());
    for g in &run.greens {
        csv.serialize(g)?;
    }
    files.push(("greens.csv", csv.into_inner()?));
    Ok(files)
}

#[derive(Debug, Clone, Args)]
pub struct TuneArgs {
    #[command(flatten)]
    pub inputs: ScenarioArgs,
    /// Evaluation seeds, e.g. 0-4.
    #[arg(long, default_value = "0-4", value_parser = parse_seeds, allow_hyphen_values = true)]
    pub seeds: std::vec::Vec<u64>,
    /// Thresholds T to try, vehicles.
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

/// Grid search of a rule's threshold: every T × seed on the native engine, the table printed
/// (and written with `--out`), the best T by mean delay.
pub fn tune(args: &TuneArgs, rule: ThresholdRule) -> Result<()> {
    let inputs = args.inputs.load()?;
    if let Some(t) = args.grid.iter().find(|t| !(t.is_finite() && **t > 0.0)) {
        anyhow::bail!("--grid: {t} is not a positive threshold");
    }
    if let Some(p) = &args.out {
        check_file(p)?;
    }
    let bar = ProgressBar::new((args.grid.len() * args.seeds.len()) as u64).with_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} runs, ETA {eta}")
            .expect("valid template"),
    );
    bar.set_message(format!("tune-{}", rule.name()));
    let runs = grid_search(rule, &args.grid, &inputs, &args.seeds, Some(&bar))?;
    bar.finish_and_clear();
    let mut rows = Vec::new();
    for (&t, r) in args.grid.iter().zip(&runs) {
        let ms: Vec<&Metrics> = r.runs.iter().map(|d| &d.metrics).collect();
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
    outln!(
        "{} threshold search on {} ×{} ({} seeds, {} s)",
        rule.name(),
        inputs.day,
        inputs.scale,
        args.seeds.len(),
        inputs.horizon_s
    )?;
    outln!(
        "{:>8} {:>16} {:>10} {:>12}",
        "T (veh)",
        "delay (s/veh)",
        "queue",
        "mean green"
    )?;
    for r in &rows {
        outln!(
            "{:>8} {:>9.2} ± {:<5.2} {:>10.2} {:>12.2}",
            r.threshold_veh,
            r.delay_s_per_veh,
            r.delay_std,
            r.queue_veh,
            r.mean_green_s
        )?;
    }
    let best = rows
        .iter()
        .min_by(|a, b| a.delay_s_per_veh.total_cmp(&b.delay_s_per_veh))
        .expect("non-empty grid");
    outln!(
        "best T = {} (delay {:.2} s/veh)",
        best.threshold_veh,
        best.delay_s_per_veh
    )?;
    if let Some(p) = &args.out {
        let mut w = csv::Writer::from_writer(Vec::new());
        for r in &rows {
            w.serialize(r)?;
        }
        let provenance = provenance(
            &format!("tune-{}", rule.name()),
            Some(&inputs),
            json!({"backend": Backend::Native, "seeds": args.seeds, "grid": args.grid}),
        );
        write_file(p, &w.into_inner()?, &provenance)?;
    }
    Ok(())
}

#[derive(Debug, Clone, Args)]
pub struct SaturationArgs {
    /// Scenario file (TOML); default: the embedded Second Ring Road intersection.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    #[command(flatten)]
    pub backend: BackendArgs,
    /// Also write the table as CSV here.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// `saturation-flow`: every lane's discharge rate from a standing queue, on one backend.
pub fn saturation_flow(args: &SaturationArgs) -> Result<()> {
    let scenario = crate::inputs::load_scenario(args.scenario.as_deref())?;
    if let Some(p) = &args.out {
        check_file(p)?;
    }
    let b = &args.backend;
    let (setup, table) =
        greentime_study::saturation::measure_on(&scenario, b.backend, b.sumo_bin.as_deref())?;
    outln!(
        "saturation flow on the {} backend: {} veh/h per lane arriving, {} s greens, first {} s of each left out, {} s",
        b.backend,
        setup.demand_veh_per_h,
        setup.green_s,
        setup.startup_s,
        setup.horizon_s
    )?;
    outln!(
        "{:>8} {:>14} {:>12} {:>10} {:>9}",
        "lane",
        "veh/h green",
        "headway s",
        "vehicles",
        "seconds"
    )?;
    for r in &table {
        outln!(
            "{:>8} {:>14.0} {:>12.3} {:>10} {:>9}",
            r.lane,
            r.veh_per_h,
            r.headway_s,
            r.vehicles,
            r.seconds
        )?;
    }
    if let Some(p) = &args.out {
        let mut w = csv::Writer::from_writer(Vec::new());
        for r in &table {
            w.serialize(r)?;
        }
        let provenance = provenance(
            "saturation-flow",
            None,
            json!({
                "backend": b.backend,
                "scenario": scenario.name,
                "scenario_net": scenario.net_origin,
                "scenario_fingerprint": scenario.fingerprint(),
            }),
        );
        write_file(p, &w.into_inner()?, &provenance)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_command_line_defaults_of_each_kind() {
        for &kind in ControllerKind::value_variants() {
            let args = ControllerArgs::defaults(kind);
            assert_eq!(args.controller, kind);
            assert_eq!(ControllerKind::from_str(&kind.to_string(), false), Ok(kind));
            assert_eq!(args.threshold, 50.0);
            assert_eq!(args.pressure_threshold, DEFAULT_PRESSURE_THRESHOLD);
            assert_eq!(args.max_gap, 3.0);
            assert_eq!(args.green, None);
        }
    }
}
