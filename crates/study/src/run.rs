//! One day of a controller on either backend.

use std::fmt;
use std::path::Path;
use std::str::FromStr;

use anyhow::Result;
use greentime_control::{Controller, DayRun, Webster, run_day};
use greentime_engine::{Departures, Engine, EngineConfig};
use greentime_scenario::{Counts, Day, DayProfile, DaySpec, Demand, Scenario, check_horizon};
use greentime_simulator::Sensors;
use greentime_sumo::{SumoOptions, SumoSim};

use crate::saturation::{self, LaneSaturation};

/// Which simulator runs the day.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// greentime's native engine (SUMO's models, re-implemented).
    Native,
    /// SUMO 1.28 over TraCI.
    Sumo,
}

impl fmt::Display for Backend {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Backend::Native => "native",
            Backend::Sumo => "sumo",
        })
    }
}

impl FromStr for Backend {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "native" => Ok(Backend::Native),
            "sumo" => Ok(Backend::Sumo),
            _ => Err(format!("unknown backend `{s}`; expected native or sumo")),
        }
    }
}

/// A loaded scenario with its counts, the day, the demand scale and the horizon.
#[derive(Debug, Clone)]
pub struct Inputs {
    pub scenario: Scenario,
    pub counts: Counts,
    pub day: DaySpec,
    pub scale: f64,
    pub horizon_s: u32,
}

impl Inputs {
    /// The default scenario and counts.
    pub fn default_for(day: DaySpec, scale: f64, horizon_s: u32) -> Inputs {
        let scenario = Scenario::default_scenario();
        let counts = Counts::default_counts(&scenario);
        Inputs {
            scenario,
            counts,
            day,
            scale,
            horizon_s,
        }
    }

    /// The demand of one run; `seed` picks the day of a `weekdays` mix. Refuses a horizon
    /// past the counts' day and a demand of more than
    /// [`greentime_scenario::MAX_VEHICLES_PER_RUN`] vehicles.
    pub fn demand(&self, seed: u64) -> Result<Demand> {
        check_horizon(self.horizon_s, &self.counts.origin)?;
        let profile = self.counts.profile(self.day, || (seed % 5) as usize)?;
        let demand = Demand::new(&self.scenario, &profile, self.scale)?;
        demand.check_size(self.horizon_s, &self.counts.origin)?;
        Ok(demand)
    }

    /// Checks what [`Inputs::demand`] checks for every day a run may draw, before any run.
    pub fn check(&self) -> Result<()> {
        check_horizon(self.horizon_s, &self.counts.origin)?;
        let days: Vec<DaySpec> = match self.day {
            DaySpec::WeekdayMix => Day::WEEKDAYS.into_iter().map(DaySpec::One).collect(),
            d => vec![d],
        };
        for day in days {
            let profile = self.counts.profile(day, || 0)?;
            Demand::new(&self.scenario, &profile, self.scale)?
                .check_size(self.horizon_s, &self.counts.origin)?;
        }
        Ok(())
    }

    /// The same inputs on another day or scale.
    pub fn with_day(&self, day: DaySpec, scale: f64) -> Inputs {
        Inputs {
            day,
            scale,
            ..self.clone()
        }
    }

    /// The day a time-of-day plan is designed for: the day itself, or the weekday mean for a
    /// mix drawn per episode (a plan is made from typical counts, not the day to come).
    pub fn design_profile(&self) -> Result<DayProfile> {
        let day = match self.day {
            DaySpec::WeekdayMix => DaySpec::AverageWeekday,
            d => d,
        };
        Ok(self.counts.profile(day, || 0)?)
    }

    /// The saturation flow of every controlled lane, measured on the native engine
    /// ([`crate::saturation`]; deterministic, a few milliseconds).
    pub fn saturation_flows(&self) -> Result<Vec<LaneSaturation>> {
        Ok(saturation::measure_on(&self.scenario, Backend::Native, None)?.1)
    }

    /// Webster's hourly plans for this day and scale, from saturation flows measured on the
    /// native engine.
    pub fn webster(&self) -> Result<Webster> {
        let sat: Vec<f64> = self
            .saturation_flows()?
            .iter()
            .map(|s| s.veh_per_h)
            .collect();
        Ok(Webster::design(
            &self.scenario,
            &self.design_profile()?,
            self.scale,
            &sat,
        ))
    }

    /// How SUMO runs the day with `seed` (from `sumo_bin` or the usual places), subscribing
    /// the readings `sensors`.
    pub fn sumo_options(
        &self,
        sumo_bin: Option<&Path>,
        seed: u64,
        sensors: Sensors,
    ) -> SumoOptions {
        SumoOptions {
            sumo_bin: sumo_bin.map(Path::to_path_buf),
            seed,
            horizon_s: self.horizon_s,
            sensors,
            ..SumoOptions::default()
        }
    }

    /// SUMO, started with `opts`, on the demand of the run with `seed`.
    pub fn sumo(&self, seed: u64, opts: &SumoOptions) -> Result<SumoSim> {
        Ok(SumoSim::launch(&self.scenario, &self.demand(seed)?, opts)?)
    }

    /// The native engine for the run with `seed`, keeping the readings `sensors`.
    pub fn engine(&self, seed: u64, sensors: Sensors) -> Result<Engine> {
        let demand = self.demand(seed)?;
        Ok(Engine::new(
            &self.scenario,
            Departures::Poisson(demand),
            EngineConfig {
                seed,
                sensors,
                ..EngineConfig::default()
            },
        ))
    }
}

/// Runs one day of `controller` on `backend`.
pub fn run_on(
    backend: Backend,
    sumo_bin: Option<&Path>,
    inputs: &Inputs,
    controller: &mut dyn Controller,
    seed: u64,
) -> Result<DayRun> {
    let plan = &inputs.scenario.signal;
    Ok(match backend {
        Backend::Native => {
            let mut engine = inputs.engine(seed, controller.sensors())?;
            run_day(&mut engine, plan, controller, inputs.horizon_s)?
        }
        Backend::Sumo => {
            let opts = inputs.sumo_options(sumo_bin, seed, controller.sensors());
            run_day(
                &mut inputs.sumo(seed, &opts)?,
                plan,
                controller,
                inputs.horizon_s,
            )?
        }
    })
}

/// Mean and sample standard deviation (0 for fewer than two values).
pub fn mean_std(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    if xs.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mean = xs.iter().sum::<f64>() / n;
    let var = if xs.len() > 1 {
        xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (mean, var.sqrt())
}
