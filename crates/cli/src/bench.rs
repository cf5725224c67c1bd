//! `bench`: the same 24-h day on the native engine and on `sumo` standalone, side by side.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use clap::Args;
use greentime_control::FixedTime;
use greentime_sumo::standalone::{RunOptions, run};
use greentime_sumo::{Routes, SignalProgram, export_scenario, find_sumo};

use crate::inputs::ScenarioArgs;
use crate::simulate::run_native;

#[derive(Debug, Clone, Args)]
pub struct BenchArgs {
    #[command(flatten)]
    pub inputs: ScenarioArgs,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Native repetitions (the fastest is reported).
    #[arg(long, default_value_t = 5)]
    pub repeat: u32,
    /// Path of the sumo binary (default: SUMO_HOME, PATH, or the eclipse-sumo Python package).
    #[arg(long)]
    pub sumo_bin: Option<PathBuf>,
}

pub fn bench(args: &BenchArgs) -> Result<()> {
    let inputs = args.inputs.load()?;
    let sumo = find_sumo(args.sumo_bin.as_deref())?;
    let green = inputs.scenario.signal.fixed_green_s;
    let mut native_s = f64::INFINITY;
    let mut metrics = None;
    for _ in 0..args.repeat.max(1) {
        let t = Instant::now();
        let run = run_native(
            &inputs,
            &mut FixedTime {
                green_s: f64::from(green),
            },
            args.seed,
        )?;
        native_s = native_s.min(t.elapsed().as_secs_f64());
        metrics = Some(run.metrics);
    }
    let metrics = metrics.expect("ran at least once");
    let dir = tempfile_dir()?;
    let demand = inputs.demand(args.seed)?;
    let exported = export_scenario(
        &dir,
        &inputs.scenario,
        Routes::Demand(&demand),
        &greentime_scenario::VehicleType::default(),
        Some(&SignalProgram::fixed_time(&inputs.scenario.signal, green)),
        inputs.horizon_s,
    )?;
    let sumo_run = run(
        &sumo,
        &exported,
        &RunOptions {
            seed: args.seed,
            end_s: inputs.horizon_s,
            ..RunOptions::default()
        },
    )?;
    let _ = std::fs::remove_dir_all(&dir);
    println!(
        "same day ({} ×{}, {} s, fixed-time {} s, seed {})",
        inputs.day, inputs.scale, inputs.horizon_s, green, args.seed
    );
    println!(
        "  native engine   {:>9.3} s wall  ({:.0} vehicles departed)",
        native_s, metrics.throughput_veh
    );
    println!(
        "  sumo standalone {:>9.3} s wall  ({})",
        sumo_run.wall_seconds,
        sumo.display()
    );
    println!(
        "  speed-up        {:>9.1}×",
        sumo_run.wall_seconds / native_s
    );
    Ok(())
}

fn tempfile_dir() -> Result<PathBuf> {
    let dir = std::env::temp_dir().join(format!("greentime-bench-{}", std::process::id()));
    Ok(dir)
}
