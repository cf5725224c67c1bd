//! Saturation flow of each controlled lane, measured on a simulator: the rate at which a standing
//! queue discharges during green once the start-up is over.

use std::path::Path;

use greentime_engine::{Departures, Engine, EngineConfig};
use greentime_scenario::{DayProfile, Demand, IntervalCounts, Scenario};
use greentime_simulator::{Sensors, SimError, Simulator};
use greentime_sumo::{SumoOptions, SumoSim};
use serde::Serialize;

use crate::run::Backend;

/// How the measurement is run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SaturationSetup {
    /// Arrivals per lane, veh/h: far above what a green share can serve, so queues never clear.
    pub demand_veh_per_h: f64,
    /// Simulated time, s.
    pub horizon_s: u32,
    /// Green of every phase, s (the plan's maximum by default).
    pub green_s: u32,
    /// Seconds at each green's start left out (the start-up: vehicles accelerating from rest).
    pub startup_s: u32,
    /// Cycles left out at the start, while the queues build up.
    pub warmup_cycles: u32,
}

impl SaturationSetup {
    /// Two hours of 60-s greens at 900 veh/h per lane (about twice what a quarter of the
    /// cycle serves), first 10 s of each green and the first two cycles left out.
    pub fn for_scenario(scenario: &Scenario) -> SaturationSetup {
        SaturationSetup {
            demand_veh_per_h: 900.0,
            horizon_s: 7200,
            green_s: scenario
                .signal
                .phases
                .iter()
                .map(|p| p.max_green_s)
                .max()
                .unwrap_or(60),
            startup_s: 10,
            warmup_cycles: 2,
        }
    }

    /// The saturating demand: every movement at `demand_veh_per_h` on each of its lanes.
    pub fn profile(&self, scenario: &Scenario) -> DayProfile {
        let hours = f64::from(self.horizon_s) / 3600.0;
        DayProfile {
            label: "saturation".into(),
            intervals: vec![IntervalCounts {
                start_s: 0,
                end_s: self.horizon_s,
                veh: scenario
                    .movements
                    .iter()
                    .map(|m| self.demand_veh_per_h * hours * m.lanes.len() as f64)
                    .collect(),
            }],
        }
    }
}

/// The measured saturation flow of one controlled lane.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LaneSaturation {
    /// The lane's id.
    pub lane: String,
    /// Vehicles per hour of green with a standing queue.
    pub veh_per_h: f64,
    /// The mean discharge headway, s.
    pub headway_s: f64,
    /// Vehicles that crossed in the measured seconds.
    pub vehicles: u64,
    /// Seconds of saturated green measured.
    pub seconds: u32,
}

/// What [`measure`] reads beyond the halting counts: the stop-line crossings.
pub const SATURATION_SENSORS: Sensors = Sensors {
    waiting: false,
    counts: true,
    detectors: false,
    outgoing: false,
    approach: false,
};

/// Runs the cycle with `setup`'s greens on `sim` (which must carry `setup.profile` as its
/// demand) and measures each controlled lane's discharge rate in the saturated part of its
/// greens: after the start-up, in greens whose queue at the start outnumbered what they served.
pub fn measure(
    sim: &mut dyn Simulator,
    scenario: &Scenario,
    setup: &SaturationSetup,
) -> Result<Vec<LaneSaturation>, SimError> {
    let plan = &scenario.signal;
    if !sim.sensors().covers(SATURATION_SENSORS) {
        return Err(SimError::Invalid(format!(
            "saturation flow: the discharge is counted at the stop lines, which the simulator was started without (it has {:?}); start it with {SATURATION_SENSORS:?}",
            sim.sensors()
        )));
    }
    if setup.startup_s >= setup.green_s {
        return Err(SimError::Invalid(format!(
            "saturation flow: the {} s start-up left out leaves nothing of a {} s green; expected a green longer than the start-up",
            setup.startup_s, setup.green_s
        )));
    }
    let lanes = scenario.controlled_lanes.len();
    let (mut vehicles, mut seconds) = (vec![0u64; lanes], vec![0u32; lanes]);
    let mut cycle = 0;
    'run: loop {
        for phase in &plan.phases {
            let at_start: Vec<(u64, u32)> = sim
                .readings()
                .iter()
                .map(|r| (r.crossed, r.halting))
                .collect();
            let mut at_startup_end: Vec<u64> = at_start.iter().map(|a| a.0).collect();
            sim.set_signal(&phase.green)?;
            sim.hold_signal(setup.green_s);
            for s in 0..setup.green_s {
                if sim.time_s() >= setup.horizon_s {
                    break 'run;
                }
                sim.step()?;
                if s + 1 == setup.startup_s {
                    at_startup_end = sim.readings().iter().map(|r| r.crossed).collect();
                }
            }
            if cycle >= setup.warmup_cycles {
                for &l in &phase.served_lanes {
                    let r = &sim.readings()[l];
                    // saturated: more vehicles stood at the green's start than it served, so
                    // the discharge never ran out of queue
                    let (crossed_0, halting_0) = at_start[l];
                    if u64::from(halting_0) > r.crossed - crossed_0 {
                        vehicles[l] += r.crossed - at_startup_end[l];
                        seconds[l] += setup.green_s - setup.startup_s;
                    }
                }
            }
            for stage in &phase.transition {
                sim.set_signal(&stage.state)?;
                sim.hold_signal(stage.duration_s);
                for _ in 0..stage.duration_s {
                    if sim.time_s() >= setup.horizon_s {
                        break 'run;
                    }
                    sim.step()?;
                }
            }
        }
        cycle += 1;
    }
    sim.finish()?;
    let ids = scenario.controlled_lane_ids();
    if let Some(l) = (0..lanes).find(|&l| seconds[l] == 0) {
        return Err(SimError::Invalid(format!(
            "saturation flow: lane {} never had a saturated green in {} s (no green started with more vehicles queued than it served); expected a lane served by a phase, with a longer horizon or more demand",
            ids[l], setup.horizon_s
        )));
    }
    Ok(scenario
        .controlled_lane_ids()
        .into_iter()
        .enumerate()
        .map(|(l, id)| {
            let rate_vps = vehicles[l] as f64 / f64::from(seconds[l].max(1));
            LaneSaturation {
                lane: id.to_string(),
                veh_per_h: rate_vps * 3600.0,
                headway_s: 1.0 / rate_vps,
                vehicles: vehicles[l],
                seconds: seconds[l],
            }
        })
        .collect())
}

/// [`measure`] with [`SaturationSetup::for_scenario`] on `backend` (SUMO from `sumo_bin` or
/// the usual places); returns the setup too, for reports.
pub fn measure_on(
    scenario: &Scenario,
    backend: Backend,
    sumo_bin: Option<&Path>,
) -> anyhow::Result<(SaturationSetup, Vec<LaneSaturation>)> {
    let setup = SaturationSetup::for_scenario(scenario);
    let demand = Demand::new(scenario, &setup.profile(scenario), 1.0)?;
    let table = match backend {
        Backend::Native => {
            let config = EngineConfig {
                sensors: SATURATION_SENSORS,
                ..EngineConfig::default()
            };
            let mut engine = Engine::new(scenario, Departures::Poisson(demand), config);
            measure(&mut engine, scenario, &setup)?
        }
        Backend::Sumo => {
            let opts = SumoOptions {
                sumo_bin: sumo_bin.map(Path::to_path_buf),
                horizon_s: setup.horizon_s,
                sensors: SATURATION_SENSORS,
                ..SumoOptions::default()
            };
            let mut sumo = SumoSim::launch(scenario, &demand, &opts)?;
            measure(&mut sumo, scenario, &setup)?
        }
    };
    Ok((setup, table))
}
