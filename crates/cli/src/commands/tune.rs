//! `tune-actuated` and `tune-max-pressure`: a threshold rule's T grid-searched over the horizon
//! (the two commands differ only in the rule).

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use greentime_simulator::Metrics;
use greentime_study::evaluate::{ThresholdRule, grid_search};
use greentime_study::output::{check_file, provenance, write_file};
use greentime_study::{Backend, mean_std};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;

use crate::inputs::{ScenarioArgs, parse_seeds};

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
