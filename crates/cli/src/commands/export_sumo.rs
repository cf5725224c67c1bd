//! `export-sumo`: a self-contained SUMO scenario (net, routes, fixed-time program, .sumocfg).

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use greentime_scenario::VehicleType;
use greentime_sumo::{Routes, SignalProgram, export_scenario};

use crate::inputs::ScenarioArgs;

#[derive(Debug, Clone, Args)]
pub struct ExportArgs {
    #[command(flatten)]
    pub inputs: ScenarioArgs,
    /// Directory to write into (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Seed that picks the day of a `weekdays` mix.
    #[arg(long, default_value_t = 0, value_parser = crate::inputs::parse_seed, allow_hyphen_values = true)]
    pub seed: u64,
    /// Green of the fixed-time program written with the scenario, s (default: the scenario's).
    #[arg(long, value_parser = crate::inputs::parse_u32, allow_hyphen_values = true)]
    pub green: Option<u32>,
}

pub fn export_sumo(args: &ExportArgs) -> Result<()> {
    let inputs = args.inputs.load()?;
    let plan = &inputs.scenario.signal;
    let green = args.green.unwrap_or(plan.fixed_green_s);
    let (lo, hi) = plan.green_bounds_s();
    if !(lo..=hi).contains(&green) {
        anyhow::bail!("--green: {green} s lies outside the scenario's green bounds [{lo}, {hi}] s");
    }
    if let Some(real) = inputs.realisation(args.seed)? {
        // route files: the run's vehicles and the scenario's own program (or a fixed-time one)
        let program = match args.green {
            Some(g) => SignalProgram::fixed_time(plan, g),
            None => SignalProgram::program(plan),
        };
        let out = greentime_sumo::export_scenario_span(
            &args.out,
            &inputs.scenario,
            Routes::Realisation(&real),
            &VehicleType::default(),
            Some(&program),
            inputs.begin_s,
            inputs.horizon_s,
        )?;
        return outln!(
            "wrote {} ({}, seed {}: {} vehicles, {} program); run: sumo-gui -c {}",
            out.dir.display(),
            inputs.demand_label(),
            args.seed,
            real.departures.len(),
            if args.green.is_some() {
                "fixed-time"
            } else {
                "the scenario's"
            },
            out.config.display()
        );
    }
    let demand = inputs.demand(args.seed)?;
    let program = SignalProgram::fixed_time(plan, green);
    let out = export_scenario(
        &args.out,
        &inputs.scenario,
        Routes::Demand(&demand),
        &VehicleType::default(),
        Some(&program),
        inputs.horizon_s,
    )?;
    outln!(
        "wrote {} ({} ×{}, {:.0} vehicles expected, fixed-time {} s); run: sumo-gui -c {}",
        out.dir.display(),
        demand.label,
        demand.scale,
        demand.expected_veh(inputs.horizon_s),
        green,
        out.config.display()
    )?;
    Ok(())
}
