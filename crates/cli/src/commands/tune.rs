//! `tune-actuated`, `tune-max-pressure` and `tune-gap-actuated`: a rule's one parameter (the
//! threshold T, or the max gap) grid-searched over the horizon (the commands differ only in the
//! rule and its default grid).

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

/// `tune-gap-actuated`'s options: those of the threshold rules, with a grid of max gaps.
#[derive(Debug, Clone, Args)]
pub struct TuneGapArgs {
    #[command(flatten)]
    pub inputs: ScenarioArgs,
    /// Evaluation seeds, e.g. 0-4.
    #[arg(long, default_value = "0-4", value_parser = parse_seeds, allow_hyphen_values = true)]
    pub seeds: std::vec::Vec<u64>,
    /// Max gaps to try, s.
    #[arg(long, value_delimiter = ',', default_values_t = [1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0])]
    pub grid: Vec<f64>,
    /// Also write the table as CSV here.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

impl From<&TuneGapArgs> for TuneArgs {
    fn from(a: &TuneGapArgs) -> TuneArgs {
        TuneArgs {
            inputs: a.inputs.clone(),
            seeds: a.seeds.clone(),
            grid: a.grid.clone(),
            out: a.out.clone(),
        }
    }
}

/// One row of the tuning table (`value`: the rule's parameter, named by
/// [`ThresholdRule::parameter`] in the CSV).
#[derive(Debug, Clone)]
pub struct TuneRow {
    pub value: f64,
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
        anyhow::bail!("--grid: {t} is not a positive {}", rule.parameter());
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
            value: t,
            delay_s_per_veh: delay,
            delay_std,
            queue_veh: queue,
            mean_green_s: green,
        });
    }
    let (what, label) = match rule {
        ThresholdRule::GapActuated => ("max gap", "max gap (s)"),
        _ => ("threshold", "T (veh)"),
    };
    outln!(
        "{} {what} search on {} ×{} ({} seeds, {} s)",
        rule.name(),
        inputs.day,
        inputs.scale,
        args.seeds.len(),
        inputs.horizon_s
    )?;
    outln!(
        "{:>8} {:>16} {:>10} {:>12}",
        label,
        "delay (s/veh)",
        "queue",
        "mean green"
    )?;
    for r in &rows {
        outln!(
            "{:>8} {:>9.2} ± {:<5.2} {:>10.2} {:>12.2}",
            r.value,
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
    let name = match rule {
        ThresholdRule::GapActuated => "max gap",
        _ => "T",
    };
    outln!(
        "best {name} = {} (delay {:.2} s/veh)",
        best.value,
        best.delay_s_per_veh
    )?;
    if let Some(p) = &args.out {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record([
            rule.parameter(),
            "delay_s_per_veh",
            "delay_std",
            "queue_veh",
            "mean_green_s",
        ])?;
        for r in &rows {
            // csv's own float format, as the rows were always written
            w.serialize((
                r.value,
                r.delay_s_per_veh,
                r.delay_std,
                r.queue_veh,
                r.mean_green_s,
            ))?;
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
