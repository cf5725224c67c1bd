//! `saturation-flow`: each controlled lane's saturation flow (Webster's input) on a backend.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use greentime_study::output::{check_file, provenance, write_file};
use serde_json::json;

use crate::args::BackendArgs;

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
