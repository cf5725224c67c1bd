//! Turning command-line options into a scenario, counts and demand.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::Result;
use clap::Args;
use greentime_scenario::routes::RouteSet;
use greentime_scenario::sumocfg::SumoConfig;
use greentime_scenario::{Counts, DaySpec, Scenario, check_scale};
pub use greentime_study::Inputs;

/// Options that pick the scenario and its demand.
#[derive(Debug, Clone, Args)]
pub struct ScenarioArgs {
    /// Scenario file (TOML); default: the embedded Second Ring Road intersection.
    #[arg(long, conflicts_with = "net")]
    pub scenario: Option<PathBuf>,
    /// A SUMO net (.net.xml): the scenario is built from it as `scenario init` would (with
    /// `--tls`).
    #[arg(long)]
    pub net: Option<PathBuf>,
    /// The traffic light to control, with `--net` or `--sumocfg` (needed when the net has
    /// more than one).
    #[arg(long)]
    pub tls: Option<String>,
    /// SUMO route files (comma-separated): the demand, read as SUMO reads them, instead of
    /// counts.
    #[arg(long, value_delimiter = ',', conflicts_with = "counts")]
    pub routes: Vec<PathBuf>,
    /// A SUMO configuration: its net, route files, additional files (signal programs),
    /// begin and end.
    #[arg(long, conflicts_with_all = ["net", "counts", "scenario"])]
    pub sumocfg: Option<PathBuf>,
    /// Turning-movement counts (CSV); default: the embedded one-week data set.
    #[arg(long)]
    pub counts: Option<PathBuf>,
    /// sun..sat, `weekday` (mean of sun-thu) or `weekdays` (one drawn per episode).
    #[arg(long, default_value = "weekday")]
    pub day: String,
    /// Demand scale factor multiplying every rate.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub scale: f64,
    /// When the run begins, s of simulation time (route files; default: the .sumocfg's, or 0).
    #[arg(long)]
    pub begin: Option<u32>,
    /// When the run ends, s of simulation time (default: the .sumocfg's, or begin + --horizon).
    #[arg(long)]
    pub end: Option<u32>,
    /// Simulated seconds (24 h by default).
    #[arg(long, default_value_t = 86_400, value_parser = parse_horizon, allow_hyphen_values = true)]
    pub horizon: u32,
    /// Share of the counts' vehicles that are trucks (SUMO's truck class), 0 to 1 (the study:
    /// 0). With route files, their own vTypes say.
    #[arg(long, default_value_t = 0.0, conflicts_with_all = ["routes", "sumocfg"])]
    pub heavy_share: f64,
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
    /// The scenario, demand and time span these options name, checked, with the scenario's
    /// warnings printed.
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
        let cfg = self
            .sumocfg
            .as_deref()
            .map(SumoConfig::from_file)
            .transpose()?;
        if let Some(c) = &cfg
            && !c.not_applied.is_empty()
        {
            crate::out::warn(&format!(
                "{}: greentime runs SUMO's defaults, not these options: {} (--seed sets the seed)",
                c.origin.display(),
                c.not_applied.join(", ")
            ));
        }
        let net_path = cfg.as_ref().map(|c| c.net.clone()).or(self.net.clone());
        let additional: Vec<PathBuf> = cfg
            .as_ref()
            .map(|c| c.additional.clone())
            .unwrap_or_default();
        let scenario = match (&self.scenario, &net_path) {
            (Some(p), _) => Scenario::from_file(p)?,
            (None, Some(net)) => {
                let tls = match &self.tls {
                    Some(t) => t.clone(),
                    None => only_light(net)?,
                };
                // signal programs in additional files replace the net's, as in SUMO
                Scenario::from_net_with(net, &tls, &additional)?.0
            }
            (None, None) => Scenario::default_scenario(),
        };
        let is_default = self.scenario.is_none() && net_path.is_none();
        let route_files: Vec<PathBuf> = match &cfg {
            Some(c) if self.routes.is_empty() => c.routes.clone(),
            _ => self.routes.clone(),
        };
        let begin_s = self.begin.or(cfg.as_ref().map(|c| c.begin_s)).unwrap_or(0);
        let end_s = match (self.end, cfg.as_ref().and_then(|c| c.end_s)) {
            (Some(e), _) => e,
            (None, Some(e)) => e,
            (None, None) => begin_s.checked_add(self.horizon).ok_or_else(|| {
                anyhow::anyhow!("--begin {begin_s} + --horizon {} overflows", self.horizon)
            })?,
        };
        if end_s <= begin_s {
            anyhow::bail!(
                "the run [{begin_s}, {end_s}) s is empty; expected --end after --begin (or a positive --horizon: 86400 = 24 h)"
            );
        }
        let routes = if route_files.is_empty() {
            None
        } else {
            if self.scale != 1.0 {
                anyhow::bail!(
                    "--scale {} applies to counts; route files give their own demand (scale their flows, or run SUMO with its --scale)",
                    self.scale
                );
            }
            // SUMO reads the additional files first: their types and routes serve the route files
            let paths: Vec<&Path> = additional
                .iter()
                .chain(&route_files)
                .map(PathBuf::as_path)
                .collect();
            let set = RouteSet::from_files(&paths, &scenario.net, begin_s)?;
            for w in &set.warnings {
                crate::out::warn(w);
            }
            if set.is_empty() {
                anyhow::bail!(
                    "{}: no <vehicle>, <trip> or <flow>; expected the demand",
                    set.origins.join(", ")
                );
            }
            Some(Arc::new(set))
        };
        if routes.is_none() && (self.begin.is_some() || cfg.is_some()) {
            anyhow::bail!(
                "--begin and --sumocfg need route files (--routes, or route-files in the .sumocfg)"
            );
        }
        let counts = match (&self.counts, &routes) {
            (Some(p), _) => Counts::from_file(p, &scenario)?,
            (None, Some(r)) => Counts::none(&scenario, &r.origins.join(",")),
            (None, None) if is_default => Counts::default_counts(&scenario),
            (None, None) => Counts::parse(
                greentime_scenario::demand::DEFAULT_COUNTS_CSV,
                "<embedded second-ring-road-week.csv>",
                &scenario,
            )
            .map_err(|e| {
                anyhow::anyhow!(
                    "scenario `{}` has no demand: give route files (--routes, --sumocfg) or counts (--counts); the embedded counts are for the study's intersection ({e})",
                    scenario.name
                )
            })?,
        };
        let inputs = Inputs {
            scenario,
            counts,
            day,
            scale,
            horizon_s: end_s,
            begin_s,
            routes,
            heavy_share: {
                if !(0.0..=1.0).contains(&self.heavy_share) {
                    anyhow::bail!(
                        "--heavy-share: {} is not a share; expected a number from 0 to 1 (0.15 = 15% trucks)",
                        self.heavy_share
                    );
                }
                self.heavy_share
            },
        };
        inputs.check()?;
        Ok(inputs)
    }
}

/// The one traffic light of a net (for `--net` without `--tls`).
fn only_light(net: &Path) -> Result<String> {
    let n = greentime_scenario::Net::from_file(net)?;
    match n.traffic_lights.as_slice() {
        [(id, _)] => Ok(id.clone()),
        [] => anyhow::bail!("{}: the net has no traffic light", net.display()),
        many => anyhow::bail!(
            "--tls: {} has {} traffic lights ({}); name the one to control",
            net.display(),
            many.len(),
            many.iter()
                .map(|(id, _)| id.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ),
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
