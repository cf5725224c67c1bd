//! One day of a controller on either backend.

use std::fmt;
use std::path::Path;
use std::str::FromStr;

use anyhow::Result;
use greentime_control::{Controller, DayRun, Webster, run_day};
use greentime_engine::{Departures, Engine, EngineConfig};
use std::sync::Arc;

use greentime_scenario::routes::{Realisation, RouteSet};
use greentime_scenario::support::{demand_refusals, refusal_message, signal_refusals};
use greentime_scenario::{
    ArrivalStream, Counts, Day, DayProfile, DaySpec, Demand, Scenario, VehicleType, check_horizon,
};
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

/// The longest run on route files, s (a week): a bound on time, whatever the files say.
pub const MAX_ROUTE_SPAN_S: u32 = 7 * 86_400;

/// A loaded scenario with its demand (counts for a day at a scale, or route files), and the
/// run's time span.
#[derive(Debug, Clone)]
pub struct Inputs {
    /// The intersection and its signal plan.
    pub scenario: Scenario,
    /// Turning-movement counts (unused when `routes` gives the demand).
    pub counts: Counts,
    /// Which day of the counts.
    pub day: DaySpec,
    /// Demand scale factor on the counts.
    pub scale: f64,
    /// When the run ends, s (simulation time: the run covers [`begin_s`, `horizon_s`)).
    pub horizon_s: u32,
    /// When the run begins, s (0 for counts).
    pub begin_s: u32,
    /// Route files, when they give the demand instead of the counts.
    pub routes: Option<Arc<RouteSet>>,
    /// Share of the counts' vehicles that are trucks (SUMO's `truck` class), in [0, 1]; the
    /// study has none.
    pub heavy_share: f64,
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
            begin_s: 0,
            routes: None,
            heavy_share: 0.0,
        }
    }

    /// The vehicles of the run with `seed` one by one, with their types: those of the route
    /// files, or the counts' arrivals when some are trucks (`None` for the study's cars only,
    /// which run on the engines' Poisson arrivals).
    pub fn realisation(&self, seed: u64) -> Result<Option<Realisation>> {
        match &self.routes {
            Some(r) => Ok(Some(r.realise(
                &self.scenario.net,
                seed,
                self.begin_s,
                self.horizon_s,
            )?)),
            None if self.heavy_share > 0.0 => Ok(Some(self.mixed_arrivals(seed)?)),
            None => Ok(None),
        }
    }

    /// The counts' arrivals of the run with `seed` (the same arrival times as the study's),
    /// each a truck with probability `heavy_share`, drawn from the seed.
    fn mixed_arrivals(&self, seed: u64) -> Result<Realisation> {
        use greentime_scenario::routes::depart::{DepartLane, DepartPos, DepartSpeed};
        use greentime_scenario::routes::vtypes::vtype_from_xml;
        use rand::{RngExt, SeedableRng};
        let demand = self.demand(seed)?;
        let arrivals = ArrivalStream::new(demand.clone(), seed).collect(self.horizon_s);
        let car = vtype_from_xml(
            greentime_sumo::export::vtype_xml("car", &VehicleType::default()).trim(),
            "the study's car",
        )
        .map_err(anyhow::Error::msg)?;
        let truck = vtype_from_xml(
            r#"<vType id="truck" vClass="truck" lcSpeedGain="0" lcKeepRight="0" lcCooperative="0"/>"#,
            "greentime's truck",
        )
        .map_err(anyhow::Error::msg)?;
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(greentime_scenario::mix_seed(seed, 6));
        let routes: Vec<Arc<Vec<String>>> = self
            .scenario
            .movements
            .iter()
            .map(|m| Arc::new(vec![m.from_edge.clone(), m.to_edge.clone()]))
            .collect();
        let departures = arrivals
            .iter()
            .enumerate()
            .map(|(n, a)| {
                let flow = &demand.flows[a.flow];
                let m = &self.scenario.movements[flow.movement];
                let truck = rng.random::<f64>() < self.heavy_share;
                greentime_scenario::routes::Departure {
                    id: format!("{}_{}.{n}", m.name, flow.depart_lane),
                    depart_ms: u64::from(a.time_s) * 1000,
                    vtype: usize::from(truck),
                    edges: routes[flow.movement].clone(),
                    lane: DepartLane::Index(flow.depart_lane),
                    pos: DepartPos::Base,
                    speed: DepartSpeed::Max,
                    speed_factor: None,
                }
            })
            .collect();
        Ok(Realisation {
            types: vec![car, truck],
            departures,
        })
    }

    /// Why the native engine cannot run these inputs as SUMO would (nothing for the study).
    pub fn native_refusals(&self, seed: u64) -> Result<Vec<greentime_scenario::support::Refusal>> {
        Ok(self.refusals_of(self.realisation(seed)?.as_ref()))
    }

    /// [`Inputs::native_refusals`] of a run's vehicles.
    fn refusals_of(&self, real: Option<&Realisation>) -> Vec<greentime_scenario::support::Refusal> {
        let mut out = signal_refusals(&self.scenario);
        if let (Some(set), Some(real)) = (&self.routes, real) {
            out.extend(demand_refusals(&self.scenario, set, real));
        }
        out
    }

    /// A short description of the demand for tables and messages.
    pub fn demand_label(&self) -> String {
        match &self.routes {
            Some(r) => format!(
                "{} [{}, {}) s",
                r.origins.join(","),
                self.begin_s,
                self.horizon_s
            ),
            None => format!("{} ×{}", self.day, self.scale),
        }
    }

    /// The demand of one run; `seed` picks the day of a `weekdays` mix. Refuses a horizon
    /// past the counts' day and a demand of more than
    /// [`greentime_scenario::MAX_VEHICLES_PER_RUN`] vehicles.
    pub fn demand(&self, seed: u64) -> Result<Demand> {
        if let Some(r) = &self.routes {
            anyhow::bail!(
                "this needs turning-movement counts, but the demand comes from route files ({}); run it on a counts CSV (--counts) or without --routes",
                r.origins.join(", ")
            );
        }
        check_horizon(self.horizon_s, &self.counts.origin)?;
        let profile = self.counts.profile(self.day, || (seed % 5) as usize)?;
        let demand = Demand::new(&self.scenario, &profile, self.scale)?;
        demand.check_size(self.horizon_s, &self.counts.origin)?;
        Ok(demand)
    }

    /// Checks what [`Inputs::demand`] checks for every day a run may draw, before any run
    /// (route files: the run's span; their vehicles are bounded as they are drawn).
    pub fn check(&self) -> Result<()> {
        if let Some(r) = &self.routes {
            let span = self.horizon_s.saturating_sub(self.begin_s);
            if span > MAX_ROUTE_SPAN_S {
                anyhow::bail!(
                    "the run [{}, {}) s is {span} s long; greentime runs route files over at most {MAX_ROUTE_SPAN_S} s (7 days); shorten it with --end ({})",
                    self.begin_s,
                    self.horizon_s,
                    r.origins.join(", ")
                );
            }
            return Ok(());
        }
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
            // a debugging aid: keep SUMO's inputs and outputs (routes, tripinfo, stderr)
            keep_dir: std::env::var_os("GREENTIME_KEEP_SUMO_DIR").map(Into::into),
            ..SumoOptions::default()
        }
    }

    /// SUMO, started with `opts`, on the demand of the run with `seed`.
    pub fn sumo(&self, seed: u64, opts: &SumoOptions) -> Result<SumoSim> {
        if let Some(real) = self.realisation(seed)? {
            let opts = SumoOptions {
                begin_s: self.begin_s,
                ..opts.clone()
            };
            return Ok(SumoSim::launch_vehicles(&self.scenario, &real, &opts)?);
        }
        Ok(SumoSim::launch(&self.scenario, &self.demand(seed)?, opts)?)
    }

    /// The native engine for the run with `seed`, keeping the readings `sensors`; refused,
    /// with the reasons, when it would not run them as SUMO does.
    pub fn engine(&self, seed: u64, sensors: Sensors) -> Result<Engine> {
        let real = self.realisation(seed)?;
        let refusals = self.refusals_of(real.as_ref());
        if !refusals.is_empty() {
            anyhow::bail!("{}", refusal_message(&refusals));
        }
        let departures = match real {
            Some(real) => Departures::Routes(real),
            None => Departures::Poisson(self.demand(seed)?),
        };
        Ok(Engine::new(
            &self.scenario,
            departures,
            EngineConfig {
                seed,
                sensors,
                begin_s: self.begin_s,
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
