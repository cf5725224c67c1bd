//! `greentime`: simulate, tune and benchmark signal controllers on the native engine and SUMO.
//!
//! Exit status: 0 on success, 2 on an error (one `error: ...` line on stderr), 141 when stdout
//! was closed by its reader, 128 + n after signal n (SIGINT 130, SIGTERM 143, SIGHUP 129).
//! Printing goes through [`out`].
#![deny(clippy::print_stdout, clippy::print_stderr)]

#[macro_use]
mod out;

mod args;
mod commands;
mod inputs;

use clap::{Parser, Subcommand};
use commands::{
    bench, bench_serve, evaluate, export_sumo, field, learning_curve, reproduce, saturation_flow,
    scenario, select, serve, simulate, train, tune, validate,
};
use greentime_study::evaluate::ThresholdRule;

/// Learning-based traffic signal control for sensor-equipped intersections.
#[derive(Debug, Parser)]
#[command(name = "greentime", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run one day with a controller and print the study's metrics.
    Simulate(simulate::SimulateArgs),
    /// Grid-search the actuated controller's threshold T over the horizon.
    TuneActuated(tune::TuneArgs),
    /// Grid-search the max-pressure controller's threshold T over the horizon.
    TuneMaxPressure(tune::TuneArgs),
    /// Grid-search the gap-actuated controller's max gap over the horizon.
    TuneGapActuated(tune::TuneGapArgs),
    /// Measure each controlled lane's saturation flow (Webster's input) on a backend.
    SaturationFlow(saturation_flow::SaturationArgs),
    /// Time the same day on the native engine and on `sumo` standalone.
    Bench(bench::BenchArgs),
    /// One `serve` runtime under the load of many intersections: decision latency, memory.
    BenchServe(bench_serve::BenchServeArgs),
    /// Reproduce the study: experiments 1-5, report, tables and figures.
    Reproduce(reproduce::ReproduceArgs),
    /// Train a PPO green-time controller on the native engine.
    Train(train::TrainArgs),
    /// Evaluate a trained policy next to fixed-time and actuated on the same seeds.
    Evaluate(evaluate::EvaluateArgs),
    /// Pick the checkpoint with the least delay on validation seeds, over training runs.
    Select(select::SelectArgs),
    /// Plot training logs (episode delay vs steps) as SVG.
    LearningCurve(learning_curve::CurveArgs),
    /// Native engine vs SUMO: every case, several seeds, a table with PASS/FAIL.
    Validate(validate::ValidateArgs),
    /// Write a scenario file from a SUMO net, or show what a scenario holds.
    Scenario(scenario::ScenarioCmd),
    /// Run controllers live: readings in and signal commands out over MQTT, an HTTP API.
    Serve(serve::ServeArgs),
    /// A simulated intersection in the field, against `serve`, with injected sensing faults.
    Field(field::FieldArgs),
    /// Write a self-contained SUMO scenario (net, routes, fixed-time program, .sumocfg).
    ExportSumo(export_sumo::ExportArgs),
}

fn main() {
    // candle's matrix products and element-wise pool: one thread (PPO's matrices are small, and
    // more threads spin against the simulators on a 2-core machine)
    // SAFETY: first thing in main, before any other thread exists.
    unsafe { greentime_rl::set_candle_threads(1) };
    out::install_signal_handling();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Simulate(a) => simulate::simulate(&a),
        Command::TuneActuated(a) => tune::tune(&a, ThresholdRule::Actuated),
        Command::TuneMaxPressure(a) => tune::tune(&a, ThresholdRule::MaxPressure),
        Command::TuneGapActuated(a) => tune::tune(&(&a).into(), ThresholdRule::GapActuated),
        Command::SaturationFlow(a) => saturation_flow::saturation_flow(&a),
        Command::Bench(a) => bench::bench(&a),
        Command::BenchServe(a) => bench_serve::bench_serve_cmd(&a),
        Command::ExportSumo(a) => export_sumo::export_sumo(&a),
        Command::Scenario(a) => scenario::scenario_cmd(&a),
        Command::Validate(a) => validate::validate(&a),
        Command::Train(a) => train::train_cmd(&a),
        Command::Reproduce(a) => reproduce::reproduce_cmd(&a),
        Command::Evaluate(a) => evaluate::evaluate_cmd(&a),
        Command::LearningCurve(a) => learning_curve::curve_cmd(&a),
        Command::Select(a) => select::select_cmd(&a),
        Command::Serve(a) => serve::serve_cmd(&a),
        Command::Field(a) => field::field_cmd(&a),
    };
    if let Err(e) = result {
        out::error(&e);
        std::process::exit(out::ERROR_STATUS);
    }
}
