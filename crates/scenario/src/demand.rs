//! Demand from turning-movement counts: piecewise-constant rates per interval, one flow per
//! (movement, lane) so that vehicles enter on their movement's lane and keep it. The counts
//! themselves are read in [`crate::counts`] (re-exported here).

pub use crate::counts::{
    Counts, DAY_S, DEFAULT_COUNTS_CSV, Day, DayProfile, DaySpec, IntervalCounts,
};
use crate::error::ScenarioError;
use crate::net::LaneId;
use crate::scenario::Scenario;

/// The most vehicles one run may expect. Every vehicle that cannot enter the network yet waits
/// in an insertion backlog, so the demand bounds the backlog and with it the memory a run
/// takes (`docs/scenario.md` §3.6 has the measurements).
pub const MAX_VEHICLES_PER_RUN: f64 = 400_000.0;

/// One stream of arrivals: a movement on one of its lanes.
#[derive(Debug, Clone, PartialEq)]
pub struct Flow {
    /// Index into [`Scenario::movements`].
    pub movement: usize,
    /// Lane index on the movement's from-edge (the departure lane).
    pub depart_lane: usize,
    /// Lanes driven: incoming, internal junction lanes, outgoing.
    pub path: Vec<LaneId>,
}

/// Arrival rates of every flow over one interval.
#[derive(Debug, Clone, PartialEq)]
pub struct DemandInterval {
    /// When the interval starts, s.
    pub start_s: u32,
    /// When it ends, s.
    pub end_s: u32,
    /// Poisson rate of each flow, vehicles per second.
    pub rate_vps: Vec<f64>,
}

/// Piecewise-constant Poisson demand, the same for both simulators.
#[derive(Debug, Clone, PartialEq)]
pub struct Demand {
    /// The day profile's label.
    pub label: String,
    /// The factor the counts were scaled by.
    pub scale: f64,
    /// The flows, by movement, then lane.
    pub flows: Vec<Flow>,
    /// The rates, interval by interval.
    pub intervals: Vec<DemandInterval>,
}

/// Checks a demand scale factor (`--scale`).
pub fn check_scale(scale: f64) -> Result<f64, ScenarioError> {
    if scale.is_finite() && scale > 0.0 {
        Ok(scale)
    } else {
        Err(ScenarioError::Option {
            option: "--scale".into(),
            message: format!(
                "{scale} is not a valid demand scale; expected a positive factor such as 0.85, 1 or 1.15"
            ),
        })
    }
}

/// Checks a run's length (`--horizon`): at least a second, at most the counts' day.
pub fn check_horizon(horizon_s: u32, counts_origin: &str) -> Result<u32, ScenarioError> {
    if horizon_s == 0 {
        return Err(ScenarioError::Option {
            option: "--horizon".into(),
            message: "0 s; expected a positive number of seconds (86400 = 24 h)".into(),
        });
    }
    if horizon_s > DAY_S {
        return Err(ScenarioError::Option {
            option: "--horizon".into(),
            message: format!(
                "{horizon_s} s is longer than the day the counts describe ({DAY_S} s = 24 h): the counts in {counts_origin} give the rates from 00:00 to 24:00, and the run would go on without traffic; expected at most {DAY_S}"
            ),
        });
    }
    Ok(horizon_s)
}

impl Demand {
    /// Refuses a demand that expects more than [`MAX_VEHICLES_PER_RUN`] vehicles in
    /// `[0, horizon_s)`; `counts_origin` names the counts in the message.
    pub fn check_size(&self, horizon_s: u32, counts_origin: &str) -> Result<(), ScenarioError> {
        let n = self.expected_veh(horizon_s);
        if n <= MAX_VEHICLES_PER_RUN {
            return Ok(());
        }
        Err(ScenarioError::Option {
            option: "--scale".into(),
            message: format!(
                "{} ×{} expects {n:.0} vehicles in {horizon_s} s; greentime runs at most {MAX_VEHICLES_PER_RUN} vehicles per run (11 times the default weekday; each vehicle that cannot enter yet is held in memory); lower --scale or check the counts in {counts_origin}",
                self.label, self.scale
            ),
        })
    }

    /// Demand of a day profile at `scale`: each movement's count is split evenly over its lanes.
    pub fn new(
        scenario: &Scenario,
        profile: &DayProfile,
        scale: f64,
    ) -> Result<Demand, ScenarioError> {
        let scale = check_scale(scale)?;
        let mut flows = Vec::new();
        for (mi, m) in scenario.movements.iter().enumerate() {
            for (&lane, path) in m.lanes.iter().zip(&m.paths) {
                flows.push(Flow {
                    movement: mi,
                    depart_lane: lane,
                    path: path.clone(),
                });
            }
        }
        let intervals = profile
            .intervals
            .iter()
            .map(|iv| {
                let dur = f64::from(iv.end_s - iv.start_s);
                let rate_vps = flows
                    .iter()
                    .map(|f| {
                        let m = &scenario.movements[f.movement];
                        iv.veh[f.movement] * scale / m.lanes.len() as f64 / dur
                    })
                    .collect();
                DemandInterval {
                    start_s: iv.start_s,
                    end_s: iv.end_s,
                    rate_vps,
                }
            })
            .collect();
        Ok(Demand {
            label: profile.label.clone(),
            scale,
            flows,
            intervals,
        })
    }

    /// Expected number of vehicles over `[0, horizon_s)`.
    pub fn expected_veh(&self, horizon_s: u32) -> f64 {
        self.intervals
            .iter()
            .map(|iv| {
                let end = iv.end_s.min(horizon_s);
                let dur = f64::from(end.saturating_sub(iv.start_s));
                iv.rate_vps.iter().sum::<f64>() * dur
            })
            .sum()
    }
}
