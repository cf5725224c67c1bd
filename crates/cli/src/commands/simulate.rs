//! `simulate`: one day with a controller, its metrics printed (and written with `--out`).

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use greentime_control::{Controller, DayRun};
use greentime_simulator::Metrics;
use greentime_study::output::{OutputDir, provenance};
use greentime_study::run_on;
use serde_json::{Value, json};

use crate::args::{BackendArgs, ControllerArgs, ControllerKind, Format};
use crate::inputs::ScenarioArgs;
use crate::out;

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
        None => args.controller.build(&inputs, args.seed)?,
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

pub fn print_metrics(title: &str, m: &Metrics) -> Result<()> {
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
