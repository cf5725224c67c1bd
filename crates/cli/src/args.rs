//! Arguments shared by several subcommands: the backend, the output format and the controllers.

use std::path::PathBuf;

use std::sync::Arc;

use anyhow::Result;
use clap::{Args, ValueEnum};
use greentime_control::{
    Actuated, Controller, FixedTime, GapActuated, MaxPressure, Program, Webster,
};
use greentime_lookahead::{Arrivals, BaseFactory, LookaheadConfig};
use greentime_study::{Backend, Inputs};
use serde_json::{Value, json};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ControllerKind {
    /// Fixed-time plan (`--green`).
    Fixed,
    /// The signal program of the scenario (or of the net's `<tlLogic>`): each phase its own
    /// green, transitions and offset, as SUMO runs a static program.
    Program,
    /// The study's queue-proportional rule, Eq. 2 (`--threshold`).
    Actuated,
    /// A trained PPO policy (`--policy DIR`), deterministic actions.
    Policy,
    /// Hourly fixed-time plans from Webster's formula on the counts and measured saturation flows.
    Webster,
    /// Green from the phase's pressure: upstream halting − downstream vehicles (`--pressure-threshold`).
    MaxPressure,
    /// Gap-based actuation: minimum green, extended while detectors see headways under `--max-gap`.
    GapActuated,
    /// Lookahead: each green tried at every candidate length on a native twin of the run, the
    /// later greens by `--lookahead-base`; the one with the least halting is kept. `--arrivals
    /// clairvoyant` (the true future: the floor) or `sampled` (`--futures` futures redrawn from
    /// the demand: a deployable model-predictive controller).
    Lookahead,
}

/// What a lookahead decides (`--lookahead-decides`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LookaheadDecides {
    /// Each green's length, at its start.
    Green,
    /// Every second after the minimum: hold or end.
    Second,
}

/// The futures a lookahead tries its candidates against (`--arrivals`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ArrivalsKind {
    /// The run's own future arrivals and dawdling: a bound on what any controller reaches.
    Clairvoyant,
    /// Futures redrawn from the demand's rates at each decision.
    Sampled,
}

impl std::fmt::Display for ControllerKind {
    /// The name `--controller` takes.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let name = self.to_possible_value().expect("no skipped kinds");
        f.write_str(name.get_name())
    }
}

/// Backend options shared by the commands.
#[derive(Debug, Clone, Args)]
pub struct BackendArgs {
    /// native (greentime's engine) or sumo (SUMO 1.28 over TraCI).
    #[arg(long, default_value = "native")]
    pub backend: Backend,
    /// Path of the sumo binary (default: SUMO_HOME, the eclipse-sumo Python package, PATH).
    #[arg(long)]
    pub sumo_bin: Option<PathBuf>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    Text,
    Json,
}

/// Options of the controllers.
#[derive(Debug, Clone, Args)]
pub struct ControllerArgs {
    #[arg(long, value_enum, default_value = "fixed")]
    pub controller: ControllerKind,
    /// Fixed-time green, s (default: the scenario's fixed_green_s, 30 s).
    #[arg(long)]
    pub green: Option<f64>,
    /// Policy directory written by `train` (for `--controller policy`).
    #[arg(long)]
    pub policy: Option<PathBuf>,
    /// Actuated threshold T, halting vehicles.
    #[arg(long, default_value_t = 50.0, allow_negative_numbers = true)]
    pub threshold: f64,
    /// Max-pressure threshold T, vehicles of pressure for the longest green (tuned by
    /// `tune-max-pressure` on the default weekday).
    #[arg(long, default_value_t = DEFAULT_PRESSURE_THRESHOLD, allow_negative_numbers = true)]
    pub pressure_threshold: f64,
    /// Gap-actuated max gap, s: a headway at the detector shorter than this extends the green.
    #[arg(long, default_value_t = 3.0, allow_negative_numbers = true)]
    pub max_gap: f64,
    /// Lookahead: the futures the candidates are tried against [default: clairvoyant].
    #[arg(long, value_enum)]
    pub arrivals: Option<ArrivalsKind>,
    /// Lookahead with sampled arrivals: futures per candidate [default: 4].
    #[arg(long, value_parser = crate::inputs::parse_u32, allow_hyphen_values = true)]
    pub futures: Option<u32>,
    /// Lookahead: the controller of the later greens of each rollout (a classical one, with
    /// its own options as given, e.g. `--max-gap`).
    #[arg(long, value_enum, default_value = "gap-actuated")]
    pub lookahead_base: ControllerKind,
    /// Lookahead: seconds looked ahead from each green start [default: two program cycles].
    #[arg(long, value_parser = crate::inputs::parse_u32, allow_hyphen_values = true)]
    pub lookahead_horizon: Option<u32>,
    /// Lookahead: what it decides — each green's length at its start, or every second after
    /// the minimum whether to hold the green (both end and hold tried on the twin).
    #[arg(long, value_enum, default_value = "green")]
    pub lookahead_decides: LookaheadDecides,
    /// Lookahead: step of the coarse grid of candidate greens, s (then every second within a
    /// step of the best; 1 tries every green).
    #[arg(long, default_value_t = 5, value_parser = crate::inputs::parse_u32, allow_hyphen_values = true)]
    pub lookahead_step: u32,
    /// Lookahead: seconds of halting charged for each vehicle still halting on the controlled
    /// lanes when a rollout's window ends (a price for the queues left; 0: none).
    #[arg(long, default_value_t = 0.0)]
    pub lookahead_terminal: f64,
}

/// A classical controller as a value, so that a lookahead can make fresh copies of its base.
#[derive(Debug, Clone)]
enum Classical {
    Fixed(FixedTime),
    Program(Program),
    Actuated(Actuated),
    Webster(Webster),
    MaxPressure(MaxPressure),
    Gap(GapActuated),
}

impl Classical {
    fn boxed(&self) -> Box<dyn Controller + Send> {
        match self.clone() {
            Classical::Fixed(c) => Box::new(c),
            Classical::Program(c) => Box::new(c),
            Classical::Actuated(c) => Box::new(c),
            Classical::Webster(c) => Box::new(c),
            Classical::MaxPressure(c) => Box::new(c),
            Classical::Gap(c) => Box::new(c),
        }
    }
}

/// `tune-max-pressure`'s best threshold on the default weekday, 5 seeds (see docs/baselines.md).
pub const DEFAULT_PRESSURE_THRESHOLD: f64 = 150.0;

fn positive(option: &str, value: f64, what: &str) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        anyhow::bail!("{option}: {value} is not a positive {what}")
    }
}

impl ControllerArgs {
    /// The options of `kind` with every other option at its command-line default (what
    /// `--controller <kind>` alone gives).
    pub fn defaults(kind: ControllerKind) -> ControllerArgs {
        #[derive(clap::Parser)]
        struct Only {
            #[command(flatten)]
            controller: ControllerArgs,
        }
        <Only as clap::Parser>::try_parse_from(["greentime", "--controller", &kind.to_string()])
            .expect("every controller kind parses with the defaults")
            .controller
    }

    /// The options the chosen controller uses (for provenance records).
    pub fn options(&self) -> Value {
        match self.controller {
            ControllerKind::Fixed => json!({"green_s": self.green}),
            ControllerKind::Actuated => json!({"threshold_veh": self.threshold}),
            ControllerKind::MaxPressure => {
                json!({"pressure_threshold_veh": self.pressure_threshold})
            }
            ControllerKind::GapActuated => json!({"max_gap_s": self.max_gap}),
            ControllerKind::Policy => json!({"policy": self.policy}),
            ControllerKind::Webster | ControllerKind::Program => json!({}),
            ControllerKind::Lookahead => {
                let base = ControllerArgs {
                    controller: self.lookahead_base,
                    ..self.clone()
                };
                let mut options = json!({
                    "arrivals": format!("{:?}", self.lookahead_config().arrivals),
                    "horizon_s": self.lookahead_horizon,
                    "coarse_step_s": self.lookahead_step,
                    "decides": format!("{:?}", self.lookahead_decides).to_lowercase(),
                    "base": self.lookahead_base.to_string(),
                    "base_options": base.options(),
                });
                // (earlier outputs had no terminal price: its key only when one is set)
                if self.lookahead_terminal != 0.0 {
                    options["terminal_s"] = json!(self.lookahead_terminal);
                }
                options
            }
        }
    }

    /// Options given for another controller than the one chosen are an error, not ignored.
    pub fn check_applicable(&self) -> Result<()> {
        if self.policy.is_some() && self.controller != ControllerKind::Policy {
            anyhow::bail!(
                "--policy is for --controller policy, not --controller {}; drop --policy or add --controller policy",
                self.controller
            );
        }
        let fixed_green = self.controller == ControllerKind::Fixed
            || (self.controller == ControllerKind::Lookahead
                && self.lookahead_base == ControllerKind::Fixed);
        if self.green.is_some() && !fixed_green {
            anyhow::bail!(
                "--green is for --controller fixed, not --controller {}; drop --green or add --controller fixed",
                self.controller
            );
        }
        if self.controller != ControllerKind::Lookahead
            && (self.arrivals.is_some() || self.futures.is_some())
        {
            anyhow::bail!(
                "--arrivals and --futures are for --controller lookahead, not --controller {}",
                self.controller
            );
        }
        if self.futures.is_some() && self.arrivals != Some(ArrivalsKind::Sampled) {
            anyhow::bail!("--futures is for --arrivals sampled; add --arrivals sampled");
        }
        if self.futures == Some(0) {
            anyhow::bail!(
                "--futures: 0 futures leave nothing to try a candidate on; give 1 or more"
            );
        }
        if matches!(
            self.lookahead_base,
            ControllerKind::Policy | ControllerKind::Lookahead
        ) {
            anyhow::bail!(
                "--lookahead-base {}: the base must be a classical controller (fixed, program, actuated, webster, max-pressure or gap-actuated)",
                self.lookahead_base
            );
        }
        Ok(())
    }

    /// How a lookahead searches, from the options.
    pub fn lookahead_config(&self) -> LookaheadConfig {
        let arrivals = match self.arrivals.unwrap_or(ArrivalsKind::Clairvoyant) {
            ArrivalsKind::Clairvoyant => Arrivals::Clairvoyant,
            ArrivalsKind::Sampled => Arrivals::Sampled {
                futures: self.futures.unwrap_or(4),
                seed: 0,
            },
        };
        LookaheadConfig {
            arrivals,
            horizon_s: self.lookahead_horizon,
            coarse_step_s: self.lookahead_step.max(1),
            terminal_s: self.lookahead_terminal,
        }
    }

    /// The controller for the run of `inputs` with `seed` (a lookahead's twin is that run's).
    pub fn build(&self, inputs: &Inputs, seed: u64) -> Result<Box<dyn Controller + Send>> {
        self.check_applicable()?;
        match self.controller {
            ControllerKind::Policy => {
                let Some(dir) = &self.policy else {
                    anyhow::bail!(
                        "--controller policy needs --policy DIR (a directory written by `greentime train`)"
                    );
                };
                Ok(Box::new(greentime_study::evaluate::load_controller(
                    dir, inputs, "ppo",
                )?))
            }
            ControllerKind::Lookahead => {
                if self.lookahead_step == 0 {
                    anyhow::bail!("--lookahead-step: 0 s is no step; give 1 or more seconds");
                }
                if !(self.lookahead_terminal.is_finite() && self.lookahead_terminal >= 0.0) {
                    anyhow::bail!(
                        "--lookahead-terminal: {} is not a number of seconds (0 or more)",
                        self.lookahead_terminal
                    );
                }
                if self.lookahead_horizon == Some(0) {
                    anyhow::bail!(
                        "--lookahead-horizon: 0 s sees nothing ahead; give 1 or more seconds"
                    );
                }
                let base = self.classical(self.lookahead_base, inputs)?;
                let factory: BaseFactory = Arc::new(move || base.boxed());
                Ok(match self.lookahead_decides {
                    LookaheadDecides::Green => Box::new(greentime_study::lookahead::lookahead(
                        inputs,
                        seed,
                        factory,
                        self.lookahead_config(),
                    )?),
                    LookaheadDecides::Second => {
                        Box::new(greentime_study::lookahead::extend_lookahead(
                            inputs,
                            seed,
                            factory,
                            self.lookahead_config(),
                        )?)
                    }
                })
            }
            kind => Ok(self.classical(kind, inputs)?.boxed()),
        }
    }

    /// The classical controller `kind` with these options.
    fn classical(&self, kind: ControllerKind, inputs: &Inputs) -> Result<Classical> {
        let plan = &inputs.scenario.signal;
        Ok(match kind {
            ControllerKind::Fixed => {
                let green_s = self.green.unwrap_or(f64::from(plan.fixed_green_s));
                if green_s.fract() != 0.0 {
                    anyhow::bail!(
                        "--green: {green_s} s is not a whole number of seconds; the simulation steps one second at a time (use {} or {})",
                        green_s.floor(),
                        green_s.ceil()
                    );
                }
                let (lo, hi) = plan.green_bounds_s();
                let (lo, hi) = (f64::from(lo), f64::from(hi));
                if !(lo..=hi).contains(&green_s) {
                    anyhow::bail!(
                        "--green: {green_s} s lies outside the scenario's green bounds [{lo}, {hi}] s"
                    );
                }
                Classical::Fixed(FixedTime { green_s })
            }
            ControllerKind::Program => Classical::Program(Program),
            ControllerKind::Actuated => Classical::Actuated(Actuated {
                threshold_veh: positive("--threshold", self.threshold, "number of vehicles")?,
            }),
            ControllerKind::Webster => Classical::Webster(inputs.webster()?),
            ControllerKind::MaxPressure => Classical::MaxPressure(MaxPressure {
                threshold_veh: positive(
                    "--pressure-threshold",
                    self.pressure_threshold,
                    "number of vehicles",
                )?,
            }),
            ControllerKind::GapActuated => Classical::Gap(GapActuated {
                max_gap_s: positive("--max-gap", self.max_gap, "number of seconds")?,
            }),
            ControllerKind::Policy | ControllerKind::Lookahead => {
                anyhow::bail!("--controller {kind} is not a classical controller")
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_command_line_defaults_of_each_kind() {
        for &kind in ControllerKind::value_variants() {
            let args = ControllerArgs::defaults(kind);
            assert_eq!(args.controller, kind);
            assert_eq!(ControllerKind::from_str(&kind.to_string(), false), Ok(kind));
            assert_eq!(args.threshold, 50.0);
            assert_eq!(args.pressure_threshold, DEFAULT_PRESSURE_THRESHOLD);
            assert_eq!(args.max_gap, 3.0);
            assert_eq!(args.green, None);
        }
    }
}
