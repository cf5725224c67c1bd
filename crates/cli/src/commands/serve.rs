//! `serve`: the controllers of one or many intersections, live over MQTT, with an HTTP API.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use greentime_serve::mqtt::BrokerUrl;
use greentime_serve::server::ServeOptions;
use greentime_serve::{EnvelopeConfig, Intersection};
use serde::Deserialize;

use crate::args::{ControllerArgs, ControllerKind};
use crate::inputs::ScenarioArgs;

#[derive(Debug, Clone, Args)]
pub struct ServeArgs {
    #[command(flatten)]
    pub inputs: ScenarioArgs,
    #[command(flatten)]
    pub controller: ControllerArgs,
    #[command(flatten)]
    pub envelope: EnvelopeArgs,
    /// The intersection's id (its topics are greentime/v1/ID/...).
    #[arg(long, default_value = "c1")]
    pub id: String,
    /// Many intersections: a TOML file of `[[intersection]]` tables (id, scenario,
    /// controller and its options; see docs/serve.md) instead of --id/--scenario/--controller.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// An external MQTT broker (mqtt://host:port) instead of the embedded one.
    #[arg(long)]
    pub broker: Option<BrokerUrl>,
    /// Where the embedded broker listens.
    #[arg(long, default_value = "127.0.0.1:1883")]
    pub mqtt_listen: SocketAddr,
    /// Where the HTTP API listens.
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub http: SocketAddr,
    /// Seed of controllers that draw (lookahead).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// The safety envelope's options.
#[derive(Debug, Clone, Args)]
pub struct EnvelopeArgs {
    /// A lane's readings older than this at a decision are stale, s.
    #[arg(long, default_value_t = 3)]
    pub max_age: u32,
    /// Seconds of good readings after a fault before the primary controller returns.
    #[arg(long, default_value_t = 10)]
    pub recover: u32,
    /// The gap-actuated fallback's max gap, s.
    #[arg(long = "fallback-max-gap", default_value_t = 3.0)]
    pub fallback_max_gap: f64,
}

impl EnvelopeArgs {
    pub fn config(&self) -> EnvelopeConfig {
        EnvelopeConfig {
            max_age_s: self.max_age,
            recover_s: self.recover,
            max_gap_s: self.fallback_max_gap,
            ..EnvelopeConfig::default()
        }
    }
}

/// One `[[intersection]]` of `--config`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Entry {
    id: String,
    scenario: Option<PathBuf>,
    #[serde(default = "default_kind")]
    controller: String,
    policy: Option<PathBuf>,
    green: Option<f64>,
    threshold: Option<f64>,
    pressure_threshold: Option<f64>,
    max_gap: Option<f64>,
}

fn default_kind() -> String {
    "fixed".into()
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ConfigFile {
    intersection: Vec<Entry>,
}

/// The intersections of `--config`: paths relative to the file's folder.
fn from_config(path: &Path, args: &ServeArgs) -> Result<Vec<Intersection>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("{}", path.display()))?;
    let file: ConfigFile = toml::from_str(&text).with_context(|| format!("{}", path.display()))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut out: Vec<Intersection> = Vec::new();
    for e in file.intersection {
        if out.iter().any(|x| x.id() == e.id) {
            anyhow::bail!("{}: intersection `{}` twice", path.display(), e.id);
        }
        let kind = ControllerKind::from_str(&e.controller, false).map_err(|_| {
            anyhow::anyhow!(
                "{}: intersection `{}`: unknown controller `{}`",
                path.display(),
                e.id,
                e.controller
            )
        })?;
        let mut c = ControllerArgs::defaults(kind);
        c.policy = e.policy.map(|p| dir.join(p));
        c.green = e.green;
        c.threshold = e.threshold.unwrap_or(c.threshold);
        c.pressure_threshold = e.pressure_threshold.unwrap_or(c.pressure_threshold);
        c.max_gap = e.max_gap.unwrap_or(c.max_gap);
        let mut inputs = args.inputs.clone();
        inputs.scenario = e.scenario.map(|s| dir.join(s));
        out.push(intersection(&e.id, &inputs, &c, args)?);
    }
    Ok(out)
}

fn intersection(
    id: &str,
    inputs: &ScenarioArgs,
    c: &ControllerArgs,
    args: &ServeArgs,
) -> Result<Intersection> {
    if id.is_empty() || id.contains(['/', '+', '#']) {
        anyhow::bail!("intersection id `{id}`: it names MQTT topics, so no `/`, `+` or `#`");
    }
    if c.controller == ControllerKind::Lookahead {
        anyhow::bail!(
            "intersection `{id}`: --controller lookahead decides on a simulated twin of the run, not on the readings; serve runs fixed, program, actuated, webster, max-pressure, gap-actuated or policy"
        );
    }
    let inputs = inputs.load()?;
    let controller = c.build(&inputs, args.seed)?;
    if controller.sensors().approach {
        anyhow::bail!(
            "intersection `{id}`: the controller reads the vehicles approaching on each lane (a policy trained with `--features approach`, as `train --preset best` makes), which serve's messages (schema version 1) do not carry; serve a policy trained without it, or a classical controller"
        );
    }
    Ok(Intersection::new(
        id,
        &inputs.scenario,
        controller,
        args.envelope.config(),
    ))
}

pub fn serve_cmd(args: &ServeArgs) -> Result<()> {
    let intersections = match &args.config {
        Some(p) => from_config(p, args)?,
        None => vec![intersection(
            &args.id,
            &args.inputs,
            &args.controller,
            args,
        )?],
    };
    let (tx, rx) = tokio::sync::watch::channel(false);
    crate::out::on_terminate(move || {
        let _ = tx.send(true);
    });
    let opts = ServeOptions {
        broker: args.broker.clone(),
        mqtt_listen: args.mqtt_listen,
        http: args.http,
    };
    crate::out::log(&format!(
        "serve: {} intersection(s): {}",
        intersections.len(),
        intersections
            .iter()
            .map(|x| format!("{} ({})", x.id(), x.controller_name()))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    greentime_serve::server::serve(intersections, &opts, rx, Arc::new(crate::out::log))
}
