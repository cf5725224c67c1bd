//! `bench`: the same 24-h day on the native engine, on `sumo` standalone and on the SUMO
//! backend (TraCI), side by side in one run.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use clap::Args;
use greentime_control::{Actuated, FixedTime, Program, run_day};
use greentime_scenario::{ArrivalStream, VehicleType};
use greentime_simulator::Sensors;
use greentime_sumo::standalone::{RunOptions, run};
use greentime_sumo::{CoreSharing, Routes, SignalProgram, SumoOptions, export_scenario, find_sumo};

use crate::inputs::{Inputs, ScenarioArgs};
use greentime_study::{Backend, run_on};

#[derive(Debug, Clone, Args)]
pub struct BenchArgs {
    #[command(flatten)]
    pub inputs: ScenarioArgs,
    #[arg(long, default_value_t = 0, value_parser = crate::inputs::parse_seed, allow_hyphen_values = true)]
    pub seed: u64,
    /// Repetitions of each measurement (the fastest is reported, with the mean).
    #[arg(long, default_value_t = 3, value_parser = crate::inputs::parse_u32, allow_hyphen_values = true)]
    pub repeat: u32,
    /// Untimed runs before each measurement (caches, allocator, CPU clock), as for every one.
    #[arg(long, default_value_t = 1, value_parser = crate::inputs::parse_u32, allow_hyphen_values = true)]
    pub warmup: u32,
    /// Also time the SUMO backend (TraCI) with the actuated controller.
    #[arg(long)]
    pub traci: bool,
    /// Path of the sumo binary (default: SUMO_HOME, the eclipse-sumo Python package, PATH).
    #[arg(long)]
    pub sumo_bin: Option<PathBuf>,
}

/// Fastest and mean of `n` timings of `f`, after `warmup` untimed runs.
fn time_it(n: u32, warmup: u32, mut f: impl FnMut() -> Result<()>) -> Result<(f64, f64)> {
    for _ in 0..warmup {
        f()?;
    }
    let mut times = Vec::new();
    for _ in 0..n {
        let t = Instant::now();
        f()?;
        times.push(t.elapsed().as_secs_f64());
    }
    let min = times.iter().copied().fold(f64::INFINITY, f64::min);
    Ok((min, times.iter().sum::<f64>() / times.len() as f64))
}

/// The actuated controller every timing of `bench` runs.
fn actuated() -> Actuated {
    Actuated {
        threshold_veh: 50.0,
    }
}

/// [`time_it`] of a day of [`actuated`] on `backend`.
fn time_actuated(
    args: &BenchArgs,
    inputs: &Inputs,
    backend: Backend,
    sumo: Option<&std::path::Path>,
) -> Result<(f64, f64)> {
    time_it(args.repeat, args.warmup, || {
        run_on(backend, sumo, inputs, &mut actuated(), args.seed).map(|_| ())
    })
}

/// One row of timings: `label`, the fastest and the mean of `t` (s) to `digits` decimals, `note`.
fn timing_row(label: &str, digits: usize, t: (f64, f64), note: &str) -> Result<()> {
    outln!("  {label:<30}{:>9.digits$} s ({:.digits$}){note}", t.0, t.1)
}

/// The rows of `sumo` standalone running `program` and of the native engine's (fastest
/// `native_s`) speed-up over it.
fn standalone_rows(
    program: &str,
    digits: usize,
    standalone: (f64, f64),
    native_s: f64,
    sumo: &std::path::Path,
) -> Result<()> {
    timing_row(
        &format!("sumo standalone, {program}"),
        digits,
        standalone,
        &format!("  {} with tripinfo + emissions", sumo.display()),
    )?;
    outln!(
        "  speed-up native vs sumo       {:>9.1}×",
        standalone.0 / native_s
    )
}

pub fn bench(args: &BenchArgs) -> Result<()> {
    if args.repeat == 0 {
        anyhow::bail!("--repeat 0: expected at least one timed run per measurement");
    }
    let inputs = args.inputs.load()?;
    let sumo = find_sumo(args.sumo_bin.as_deref())?;
    if inputs.routes.is_some() {
        return bench_routes(args, &inputs, &sumo);
    }
    let plan = &inputs.scenario.signal;
    let green = plan.fixed_green_s;
    let mut departed = 0.0;
    let native = time_it(args.repeat, args.warmup, || {
        let run = run_on(
            Backend::Native,
            None,
            &inputs,
            &mut FixedTime {
                green_s: f64::from(green),
            },
            args.seed,
        )?;
        departed = run.metrics.throughput_veh;
        Ok(())
    })?;
    let native_act = time_actuated(args, &inputs, Backend::Native, None)?;
    // sumo standalone on the same day: same arrivals, the fixed-time plan as a static program
    let dir = greentime_sumo::reaper::TempFolder::new()?;
    let demand = inputs.demand(args.seed)?;
    let arrivals = ArrivalStream::new(demand.clone(), args.seed).collect(inputs.horizon_s);
    let exported = export_scenario(
        dir.path(),
        &inputs.scenario,
        Routes::Arrivals(&demand, &arrivals),
        &VehicleType::default(),
        Some(&SignalProgram::fixed_time(plan, green)),
        inputs.horizon_s,
    )?;
    // the same outputs as greentime's runs: trip info with the emissions device on every vehicle
    let opts = RunOptions {
        seed: args.seed,
        end_s: inputs.horizon_s,
        tripinfo: true,
        fcd: false,
    };
    let standalone = time_it(args.repeat, args.warmup, || {
        run(&sumo, &exported, &opts).map(|_| ()).map_err(Into::into)
    })?;
    outln!(
        "same day: {} ×{}, {} s, seed {}, {departed:.0} vehicles; fastest (mean) of {} runs after {} untimed",
        inputs.day,
        inputs.scale,
        inputs.horizon_s,
        args.seed,
        args.repeat,
        args.warmup
    )?;
    timing_row("native engine, fixed-time", 3, native, "")?;
    timing_row("native engine, actuated", 3, native_act, "")?;
    standalone_rows("fixed-time", 3, standalone, native.0, &sumo)?;
    if args.traci {
        let backend = time_actuated(args, &inputs, Backend::Sumo, Some(&sumo))?;
        timing_row(
            "SUMO backend (TraCI), actuated",
            3,
            backend,
            "  SUMO and client on one core, the readings actuated uses",
        )?;
        outln!(
            "  backend / standalone          {:>9.2}×",
            backend.0 / standalone.0
        )?;
        // what the two choices behind that figure are worth, one run each
        let variant = |sensors: Sensors, cores: CoreSharing| -> Result<f64> {
            let opts = SumoOptions {
                cores,
                ..inputs.sumo_options(Some(&sumo), args.seed, sensors)
            };
            let t = Instant::now();
            let mut sim = inputs.sumo(args.seed, &opts)?;
            run_day(&mut sim, plan, &mut actuated(), inputs.horizon_s)?;
            Ok(t.elapsed().as_secs_f64())
        };
        let all = variant(Sensors::ALL, CoreSharing::OneCore)?;
        outln!(
            "    with every reading subscribed{all:>9.3} s (1 run)  waiting, counts, detectors, downstream: {:.2}×",
            all / standalone.0
        )?;
        let free = variant(Sensors::default(), CoreSharing::Free)?;
        outln!(
            "    SUMO and client not pinned   {free:>9.3} s (1 run)  {:.2}×",
            free / standalone.0
        )?;
    }
    Ok(())
}

/// A user's route files: the native engine with the signal program against `sumo` standalone
/// running the net's own program on the same vehicles, with the same outputs.
fn bench_routes(args: &BenchArgs, inputs: &Inputs, sumo: &std::path::Path) -> Result<()> {
    let mut departed = 0.0;
    let native = time_it(args.repeat, args.warmup, || {
        let run = run_on(Backend::Native, None, inputs, &mut Program, args.seed)?;
        departed = run.metrics.throughput_veh;
        Ok(())
    })?;
    let real = inputs
        .realisation(args.seed)?
        .expect("route inputs have a realisation");
    let dir = tempfile::tempdir()?;
    let net = dir.path().join("net.net.xml");
    std::fs::write(&net, &inputs.scenario.net_xml)?;
    let routes = dir.path().join("routes.rou.xml");
    std::fs::write(&routes, greentime_sumo::realisation_xml(&real))?;
    let program = dir.path().join("program.add.xml");
    std::fs::write(
        &program,
        greentime_sumo::export::signal_xml(
            &inputs.scenario,
            &SignalProgram::program(&inputs.scenario.signal),
        ),
    )?;
    let tripinfo = dir.path().join("tripinfo.xml");
    let standalone = time_it(args.repeat, args.warmup, || {
        let out = std::process::Command::new(sumo)
            .arg("-n")
            .arg(&net)
            .arg("-r")
            .arg(&routes)
            .arg("-a")
            .arg(&program)
            .args([
                "--begin",
                &inputs.begin_s.to_string(),
                "--end",
                &inputs.horizon_s.to_string(),
            ])
            .args(["--seed", &args.seed.to_string()])
            .args(greentime_sumo::reaper::QUIET_ARGS)
            .arg("--tripinfo-output")
            .arg(&tripinfo)
            .args(["--device.emissions.probability", "1"])
            .output()?;
        if !out.status.success() {
            anyhow::bail!(
                "sumo failed: {}",
                String::from_utf8_lossy(&out.stderr).trim()
            );
        }
        Ok(())
    })?;
    outln!(
        "same vehicles: {}, seed {}, {departed:.0} vehicles; fastest (mean) of {} runs after {} untimed",
        inputs.demand_label(),
        args.seed,
        args.repeat,
        args.warmup
    )?;
    timing_row("native engine, program", 4, native, "")?;
    standalone_rows("program", 4, standalone, native.0, sumo)?;
    Ok(())
}
