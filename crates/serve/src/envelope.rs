//! The safety envelope's view of the detectors: each lane's last good values and when they
//! were measured, the checks a lane's values pass before a controller may see them, and which
//! lanes are alive at a decision.

use greentime_simulator::{LaneReading, Sensors};

use crate::reject::Reject;
use crate::schema::{LaneValues, Num};

/// The most a lane's `waiting_s` may be, s (a week of waiting on every vehicle would not
/// reach it; larger is corruption).
const MAX_WAITING_S: f64 = 1.0e8;

/// The most a lane's `since_detection_s` may be, s (a year).
const MAX_SINCE_DETECTION_S: f64 = 3.2e7;

/// One lane's last accepted values.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LaneState {
    /// The values, as the controllers read them (NaN where not sensed).
    pub reading: LaneReading,
    /// When they were measured, s (`None` before the first).
    pub time_s: Option<u32>,
    /// Which of the optional values the last reading carried.
    pub has: Sensors,
}

impl LaneState {
    /// Whether the lane's values are at most `max_age_s` old at `now_s`.
    pub fn alive(&self, now_s: u32, max_age_s: u32) -> bool {
        self.time_s
            .is_some_and(|t| now_s.saturating_sub(t) <= max_age_s)
    }
}

/// The checks on one lane: each value finite, non-negative, counts whole and within what a lane
/// of `capacity_veh` vehicles can hold, halting ≤ vehicles, the crossed counter not going back.
/// Returns the lane's new state or why its values are rejected.
pub fn check_lane(
    v: &LaneValues,
    capacity_veh: f64,
    previous: &LaneState,
    time_s: u32,
) -> Result<LaneState, Reject> {
    let lane = || v.lane.clone();
    let num = |x: Num, field: &'static str, whole: bool, max: f64| -> Result<f64, Reject> {
        let x = x.value();
        if !x.is_finite() {
            return Err(Reject::NonFinite(lane(), field));
        }
        if x < 0.0 {
            return Err(Reject::Negative(lane(), field));
        }
        if whole && x.fract() != 0.0 {
            return Err(Reject::Fractional(lane(), field));
        }
        if x > max {
            return Err(Reject::OutOfRange(lane(), field, x));
        }
        Ok(x)
    };
    let opt = |x: Option<Num>, field, whole, max| x.map(|x| num(x, field, whole, max)).transpose();
    let halting = num(v.halting, "halting", true, capacity_veh)?;
    let vehicles = opt(v.vehicles, "vehicles", true, capacity_veh)?;
    // a counter of a day's vehicles: far below 2^53
    let crossed = opt(v.crossed, "crossed", true, 9.0e15)?;
    let waiting = opt(v.waiting_s, "waiting_s", false, MAX_WAITING_S)?;
    let since = opt(
        v.since_detection_s,
        "since_detection_s",
        false,
        MAX_SINCE_DETECTION_S,
    )?;
    if vehicles.is_some_and(|n| halting > n) {
        return Err(Reject::Inconsistent(lane()));
    }
    if let Some(c) = crossed
        && previous.has.counts
        && (c as u64) < previous.reading.crossed
    {
        return Err(Reject::CounterBackwards(lane()));
    }
    Ok(LaneState {
        reading: LaneReading {
            halting: halting as u32,
            waiting_s: waiting.unwrap_or(f64::NAN),
            vehicles: vehicles.unwrap_or(0.0) as u32,
            crossed: crossed.unwrap_or(0.0) as u64,
            since_detection_s: since.unwrap_or(f64::NAN),
            // schema version 1 carries no approach readings (serve refuses controllers that
            // read them)
            approach_moving: Default::default(),
        },
        time_s: Some(time_s),
        has: Sensors {
            waiting: waiting.is_some(),
            counts: vehicles.is_some() && crossed.is_some(),
            detectors: since.is_some(),
            outgoing: false,
            approach: false,
        },
    })
}

/// What the detectors allow at a decision.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Health {
    /// Per controlled lane: alive (fresh values).
    pub alive: Vec<bool>,
    /// Whether every controlled lane is alive with every value the primary controller reads,
    /// and the outgoing lanes too when it reads them.
    pub complete: bool,
    /// Why not, for the log (`stale E2C_1 (age 5 s)`, ...).
    pub reasons: Vec<String>,
}

/// The detectors' health at `now_s` for a controller that reads `needs`.
pub fn health(
    lanes: &[LaneState],
    downstream: &[LaneState],
    lane_ids: &[String],
    now_s: u32,
    max_age_s: u32,
    needs: Sensors,
) -> Health {
    let mut reasons = Vec::new();
    let mut alive = Vec::with_capacity(lanes.len());
    for (l, id) in lanes.iter().zip(lane_ids) {
        let ok = l.alive(now_s, max_age_s);
        if !ok {
            reasons.push(match l.time_s {
                None => format!("missing {id}"),
                Some(t) => format!("stale {id} (age {} s)", now_s.saturating_sub(t)),
            });
        } else if !l.has.covers(Sensors {
            outgoing: false,
            ..needs
        }) {
            reasons.push(format!("incomplete {id}"));
        }
        alive.push(ok);
    }
    if needs.outgoing && !downstream.iter().all(|d| d.alive(now_s, max_age_s)) {
        reasons.push("stale downstream lanes".into());
    }
    Health {
        alive,
        complete: reasons.is_empty(),
        reasons,
    }
}

/// The envelope's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnvelopeConfig {
    /// A lane's values older than this at a decision are stale, s (`--max-age`).
    pub max_age_s: u32,
    /// After a fault, seconds of good readings before the primary controller returns.
    pub recover_s: u32,
    /// The gap-actuated fallback's max gap, s.
    pub max_gap_s: f64,
    /// Readings timestamped further than this ahead of the clock are rejected, s.
    pub max_ahead_s: u32,
}

impl Default for EnvelopeConfig {
    fn default() -> Self {
        EnvelopeConfig {
            max_age_s: 3,
            recover_s: 10,
            max_gap_s: 3.0,
            max_ahead_s: 60,
        }
    }
}

/// A lane's capacity, vehicles: generous (a vehicle and its gap take more than 3 m), so that
/// only corruption exceeds it.
pub(crate) fn capacity_of(length_m: f64) -> f64 {
    (length_m / 3.0).ceil() + 2.0
}
