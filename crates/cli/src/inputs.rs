//! Turning command-line options into a scenario, counts and demand.

use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::Args;
use greentime_scenario::{Counts, DaySpec, Scenario, check_scale};
pub use greentime_study::Inputs;

/// Options that pick the scenario and its demand.
#[derive(Debug, Clone, Args)]
pub struct ScenarioArgs {
    /// Scenario file (TOML); default: the embedded Second Ring Road intersection.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Turning-movement counts (CSV); default: the embedded one-week data set.
    #[arg(long)]
    pub counts: Option<PathBuf>,
    /// sun..sat, `weekday` (mean of sun-thu) or `weekdays` (one drawn per episode).
    #[arg(long, default_value = "weekday")]
    pub day: String,
    /// Demand scale factor multiplying every rate.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub scale: f64,
    /// Simulated seconds (24 h by default).
    #[arg(long, default_value_t = 86_400, value_parser = parse_horizon, allow_hyphen_values = true)]
    pub horizon: u32,
}

/// Reads a scenario file (or the embedded one) and prints its warnings.
pub fn load_scenario(path: Option<&Path>) -> Result<Scenario> {
    let scenario = match path {
        Some(p) => Scenario::from_file(p)?,
        None => Scenario::default_scenario(),
    };
    for w in &scenario.warnings {
        crate::out::warn(w);
    }
    Ok(scenario)
}

impl ScenarioArgs {
    /// The inputs, checked, with the scenario's warnings printed.
    pub fn load(&self) -> Result<Inputs> {
        let inputs = self.load_quiet()?;
        for w in &inputs.scenario.warnings {
            crate::out::warn(w);
        }
        Ok(inputs)
    }

    /// [`ScenarioArgs::load`] without printing the warnings (for repeated loads).
    pub fn load_quiet(&self) -> Result<Inputs> {
        let day: DaySpec = self.day.parse()?;
        let scale = check_scale(self.scale)?;
        let scenario = match &self.scenario {
            Some(p) => Scenario::from_file(p)?,
            None => Scenario::default_scenario(),
        };
        let counts = match &self.counts {
            Some(p) => Counts::from_file(p, &scenario)?,
            None => Counts::default_counts(&scenario),
        };
        let inputs = Inputs {
            scenario,
            counts,
            day,
            scale,
            horizon_s: self.horizon,
        };
        inputs.check()?;
        Ok(inputs)
    }
}

/// Parses `0-4`, `0,2,5` or `3`; a seed listed twice is an error (it would count twice in
/// the means).
pub fn parse_seeds(s: &str) -> Result<Vec<u64>, String> {
    let mut out: Vec<u64> = Vec::new();
    for part in s.split(',') {
        let part = part.trim();
        let bad = || {
            format!(
                "`{s}` is not a seed list; expected e.g. 0-4, 0,2,5 or 3 (seeds are whole numbers >= 0)"
            )
        };
        let (a, b): (u64, u64) = match part.split_once('-') {
            Some((a, b)) => (a.parse().map_err(|_| bad())?, b.parse().map_err(|_| bad())?),
            None => {
                let a = part.parse().map_err(|_| bad())?;
                (a, a)
            }
        };
        if a > b {
            return Err(bad());
        }
        if let Some(d) = out.iter().find(|&&x| (a..=b).contains(&x)) {
            return Err(format!(
                "`{s}` lists seed {d} twice; expected each seed once"
            ));
        }
        if b - a >= 100_000 {
            return Err(format!(
                "`{s}` lists {} seeds; expected at most 100000",
                b - a + 1
            ));
        }
        out.extend(a..=b);
    }
    Ok(out)
}

/// A seed (`--seed`): `-1` or `2.5` get a message saying what a seed is, not clap's
/// "unexpected argument".
pub fn parse_seed(s: &str) -> Result<u64, String> {
    s.parse().map_err(|_| {
        format!(
            "`{s}` is not a seed; expected a whole number from 0 to {}",
            u64::MAX
        )
    })
}

/// Simulated seconds (`--horizon`; its range is checked with the counts).
pub fn parse_horizon(s: &str) -> Result<u32, String> {
    s.parse().map_err(|_| {
        format!(
            "`{s}` is not a number of seconds; expected a whole number from 1 to {} (24 h)",
            greentime_scenario::DAY_S
        )
    })
}

/// A whole number of steps or runs (`--repeat`, `--green`, ...).
pub fn parse_u32(s: &str) -> Result<u32, String> {
    s.parse()
        .map_err(|_| format!("`{s}` is not a whole number from 0 to {}", u32::MAX))
}

/// As [`parse_u32`], for the larger counts (`--timesteps`, `--jobs`, ...).
pub fn parse_u64(s: &str) -> Result<u64, String> {
    s.parse()
        .map_err(|_| format!("`{s}` is not a whole number from 0 to {}", u64::MAX))
}

/// As [`parse_u32`], for sizes.
pub fn parse_usize(s: &str) -> Result<usize, String> {
    s.parse()
        .map_err(|_| format!("`{s}` is not a whole number from 0 to {}", usize::MAX))
}
