//! Arguments shared by several subcommands: the backend, the output format and the controllers.

use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, ValueEnum};
use greentime_control::{Actuated, Controller, FixedTime, GapActuated, MaxPressure, Program};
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
        if self.green.is_some() && self.controller != ControllerKind::Fixed {
            anyhow::bail!(
                "--green is for --controller fixed, not --controller {}; drop --green or add --controller fixed",
                self.controller
            );
        }
        Ok(())
    }

    pub fn build(&self, inputs: &Inputs) -> Result<Box<dyn Controller + Send>> {
        self.check_applicable()?;
        let plan = &inputs.scenario.signal;
        Ok(match self.controller {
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
                Box::new(FixedTime { green_s })
            }
            ControllerKind::Program => Box::new(Program),
            ControllerKind::Actuated => Box::new(Actuated {
                threshold_veh: positive("--threshold", self.threshold, "number of vehicles")?,
            }),
            ControllerKind::Webster => Box::new(inputs.webster()?),
            ControllerKind::MaxPressure => Box::new(MaxPressure {
                threshold_veh: positive(
                    "--pressure-threshold",
                    self.pressure_threshold,
                    "number of vehicles",
                )?,
            }),
            ControllerKind::GapActuated => Box::new(GapActuated {
                max_gap_s: positive("--max-gap", self.max_gap, "number of seconds")?,
            }),
            ControllerKind::Policy => {
                let Some(dir) = &self.policy else {
                    anyhow::bail!(
                        "--controller policy needs --policy DIR (a directory written by `greentime train`)"
                    );
                };
                let (policy, _) = greentime_study::evaluate::load_policy(dir, inputs)?;
                Box::new(greentime_study::PolicyController {
                    policy,
                    name: "ppo".into(),
                })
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
