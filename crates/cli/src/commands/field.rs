//! `field`: a simulated intersection in the field, talking to `serve` over MQTT, with
//! injected sensing faults; the day's metrics as `simulate` reports them, plus the envelope's.

use std::time::Duration;

use anyhow::Result;
use clap::Args;
use greentime_serve::faults::{FailedLane, Faults, Injector};
use greentime_serve::field::{FieldRun, run_field};
use greentime_serve::mqtt::{BrokerUrl, MqttLink};
use greentime_simulator::Sensors;
use greentime_study::Backend;

use crate::args::{BackendArgs, Format};
use crate::inputs::ScenarioArgs;
use crate::out;

#[derive(Debug, Clone, Args)]
pub struct FieldArgs {
    #[command(flatten)]
    pub inputs: ScenarioArgs,
    #[command(flatten)]
    pub backend: BackendArgs,
    /// The intersection's id, as `serve` knows it.
    #[arg(long, default_value = "c1")]
    pub id: String,
    /// The MQTT broker `serve` uses.
    #[arg(long, default_value = "mqtt://127.0.0.1:1883")]
    pub broker: BrokerUrl,
    /// Seed of the run's random streams (and of the faults).
    #[arg(long, default_value_t = 0, value_parser = crate::inputs::parse_seed, allow_hyphen_values = true)]
    pub seed: u64,
    #[arg(long, value_enum, default_value = "text")]
    pub format: Format,
    /// Probability that a reading is lost.
    #[arg(long, default_value_t = 0.0)]
    pub drop: f64,
    /// Latency of the readings, ms (whole seconds of simulation time, rounded up).
    #[arg(long, default_value_t = 0)]
    pub delay_ms: u32,
    /// Probability that a reading is sent twice.
    #[arg(long, default_value_t = 0.0)]
    pub duplicate: f64,
    /// Probability that a reading is held back behind the next.
    #[arg(long, default_value_t = 0.0)]
    pub reorder: f64,
    /// Probability that a reading is corrupted.
    #[arg(long, default_value_t = 0.0)]
    pub corrupt: f64,
    /// Relative noise of the counts and waiting times (0.1: ±10%).
    #[arg(long, default_value_t = 0.0)]
    pub noise: f64,
    /// A failed detector: LANE (all run) or LANE@FROM-UNTIL (s); repeatable.
    #[arg(long)]
    pub fail_lane: Vec<FailedLane>,
    /// How long the cabinet waits for a command before it decides alone, ms.
    #[arg(long, default_value_t = 5000)]
    pub timeout_ms: u64,
}

pub fn field_cmd(args: &FieldArgs) -> Result<()> {
    let faults = Faults {
        drop: args.drop,
        delay_ms: args.delay_ms,
        duplicate: args.duplicate,
        reorder: args.reorder,
        corrupt: args.corrupt,
        noise: args.noise,
        failed: args.fail_lane.clone(),
    };
    faults.check().map_err(anyhow::Error::msg)?;
    let inputs = args.inputs.load()?;
    let lanes = inputs.scenario.controlled_lane_ids();
    for f in &faults.failed {
        if !lanes.contains(&f.lane.as_str()) {
            anyhow::bail!(
                "--fail-lane {}: not a controlled lane (they are {})",
                f.lane,
                lanes.join(", ")
            );
        }
    }
    let mut link = MqttLink::connect(&args.broker, &args.id)?;
    let injector = Injector::new(faults, args.seed);
    let timeout = Duration::from_millis(args.timeout_ms);
    let (scenario, horizon) = (&inputs.scenario, inputs.horizon_s);
    let run = match args.backend.backend {
        Backend::Native => {
            let sim = inputs.engine(args.seed, Sensors::ALL)?;
            run_field(
                sim, scenario, &args.id, injector, &mut link, horizon, timeout,
            )?
        }
        Backend::Sumo => {
            let b = &args.backend;
            let opts = inputs.sumo_options(b.sumo_bin.as_deref(), args.seed, Sensors::ALL);
            let sim = inputs.sumo(args.seed, &opts)?;
            run_field(
                sim, scenario, &args.id, injector, &mut link, horizon, timeout,
            )?
        }
    };
    print(args, &inputs.demand_label(), &run)
}

fn print(args: &FieldArgs, demand: &str, run: &FieldRun) -> Result<()> {
    match args.format {
        Format::Json => {
            let mut v = serde_json::to_value(&run.day.metrics)?;
            v["envelope"] = serde_json::to_value(&run.envelope)?;
            outln!("{}", serde_json::to_string(&v)?)
        }
        Format::Text => {
            crate::commands::simulate::print_metrics(
                &format!(
                    "field `{}` on {demand} seed {} ({} backend)",
                    args.id, args.seed, args.backend.backend
                ),
                &run.day.metrics,
            )?;
            let e = &run.envelope;
            out::print(&format!(
                "  fallback    {:>10.1} % of green time ({} s; {} entries, {} releases)
  rejected    {:>10} messages
  greens      {:>10} to {} s applied ({} out of bounds)
  timeouts    {:>10}
  injected    {} dropped, {} duplicated, {} reordered, {} corrupted of {} readings
",
                100.0 * e.fallback_share,
                e.fallback_green_s,
                e.fallback_entries,
                e.fallback_releases,
                e.rejected_messages,
                e.min_green_applied_s,
                e.max_green_applied_s,
                e.greens_out_of_bounds,
                e.command_timeouts,
                e.injected.dropped,
                e.injected.duplicated,
                e.injected.reordered,
                e.injected.corrupted,
                e.injected.readings,
            ))
        }
    }
}
