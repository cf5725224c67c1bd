//! `bench-serve`: one `serve` runtime under the load of many intersections.

use anyhow::Result;
use clap::Args;
use greentime_control::Controller;

use crate::args::{ControllerArgs, Format};
use crate::inputs::ScenarioArgs;
use crate::out;

#[derive(Debug, Clone, Args)]
pub struct BenchServeArgs {
    #[command(flatten)]
    pub inputs: ScenarioArgs,
    #[command(flatten)]
    pub controller: ControllerArgs,
    /// Intersections served by the one runtime.
    #[arg(long, default_value_t = 1000, value_parser = crate::inputs::parse_usize)]
    pub intersections: usize,
    /// Seconds of load (one reading and one request per intersection per second).
    #[arg(long, default_value_t = 30, value_parser = crate::inputs::parse_u32)]
    pub seconds: u32,
    #[arg(long, value_enum, default_value = "text")]
    pub format: Format,
}

pub fn bench_serve_cmd(args: &BenchServeArgs) -> Result<()> {
    if args.intersections == 0 || args.seconds == 0 {
        anyhow::bail!("--intersections and --seconds: give 1 or more");
    }
    let inputs = args.inputs.load()?;
    let make = || -> Result<Box<dyn Controller + Send>> { args.controller.build(&inputs, 0) };
    let r = greentime_serve::bench::bench_serve(
        &inputs.scenario,
        &make,
        args.intersections,
        args.seconds,
    )?;
    match args.format {
        Format::Json => outln!("{}", serde_json::to_string(&r)?),
        Format::Text => out::print(&format!(
            "serve: {} intersections ({}), {} s of load, {:.0} messages/s
  answered    {} of {} requests
  latency     p50 {:.3} ms, p99 {:.3} ms, p99.9 {:.3} ms, max {:.3} ms
  memory      {:.1} MiB resident at the end, {:.1} MiB peak
",
            r.intersections,
            r.controller,
            r.seconds,
            r.messages_per_s,
            r.answered,
            r.requests,
            r.p50_ms,
            r.p99_ms,
            r.p999_ms,
            r.max_ms,
            r.rss_mib,
            r.peak_rss_mib
        )),
    }
}
