//! Controllers: each picks the duration of the green about to start.

use greentime_scenario::{Phase, SignalPlan};
use greentime_simulator::{LaneReading, Sensors};

/// What a controller sees at a decision: the start of a green or, for a controller that
/// extends greens, each second after the planned part.
#[derive(Debug, Clone, Copy)]
pub struct Decision<'a> {
    /// Simulation time now, s (at a green's start: its first step).
    pub time_s: u32,
    /// Index of the phase about to be served (or being served, when extending).
    pub phase: usize,
    /// Seconds of this green run so far (0 at its start).
    pub green_elapsed_s: u32,
    /// Detector readings of the controlled lanes, scenario order.
    pub readings: &'a [LaneReading],
    /// Readings of the outgoing lanes ([`greentime_scenario::Scenario::outgoing_lanes`] order;
    /// `vehicles` only).
    pub downstream: &'a [LaneReading],
    /// Seconds since this phase's last green ended (0 before its first green). The study's
    /// "elapsed time spent in that phase" is always 0 at a green's start, so this is used instead.
    /// While a green is extended it still counts from that previous green.
    pub since_last_green_s: f64,
    /// The signal plan.
    pub plan: &'a SignalPlan,
}

impl Decision<'_> {
    /// The phase about to be served (or being served).
    pub fn phase_plan(&self) -> &Phase {
        &self.plan.phases[self.phase]
    }

    /// Halting vehicles on the lanes the phase about to start serves.
    pub fn served_halting(&self) -> u32 {
        self.plan.phases[self.phase]
            .served_lanes
            .iter()
            .map(|&l| self.readings[l].halting)
            .sum()
    }
}

/// A signal controller: picks the green duration, s, at each green start. The loop clamps the
/// answer to the plan's [min, max] green and rounds it to whole steps. A controller that decides
/// every second (gap-based actuation) returns the minimum it wants and then answers
/// [`Controller::extend`] after each further second.
pub trait Controller {
    /// A short name for tables (`fixed`, `actuated`, ...).
    fn name(&self) -> String;
    /// The green wanted for the phase about to start, s.
    fn green_s(&mut self, decision: &Decision<'_>) -> f64;
    /// Asked after each second once the green has run what [`Controller::green_s`] chose (and
    /// until the plan's maximum): hold the green one more second? The default never does, so
    /// the loop runs the green as planned.
    fn extend(&mut self, _now: &Decision<'_>) -> bool {
        false
    }
    /// The readings beyond the basic per-lane counts the controller uses; the loop refuses
    /// to run it on a simulator without them.
    fn sensors(&self) -> Sensors {
        Sensors::default()
    }
}

/// Fixed-time control: the same green every phase.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixedTime {
    /// The green of every phase, s.
    pub green_s: f64,
}

impl Controller for FixedTime {
    fn name(&self) -> String {
        "fixed".into()
    }
    fn green_s(&mut self, _decision: &Decision<'_>) -> f64 {
        self.green_s
    }
}

/// The signal program as the net (or scenario file) gives it: every phase its program green,
/// as SUMO runs a static `<tlLogic>`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Program;

impl Controller for Program {
    fn name(&self) -> String {
        "program".into()
    }
    fn green_s(&mut self, d: &Decision<'_>) -> f64 {
        f64::from(d.phase_plan().program_green_s)
    }
}

/// The study's actuated rule (Eq. 2): g = G_min + min(Q/T, 1)·(G_max − G_min), with Q the halting
/// vehicles on the lanes the phase about to start serves and T a saturation threshold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuated {
    /// T: the halting vehicles at which the green reaches its maximum.
    pub threshold_veh: f64,
}

impl Controller for Actuated {
    fn name(&self) -> String {
        "actuated".into()
    }
    fn green_s(&mut self, d: &Decision<'_>) -> f64 {
        let q = f64::from(d.served_halting());
        let p = d.phase_plan();
        let (lo, hi) = (f64::from(p.min_green_s), f64::from(p.max_green_s));
        lo + (q / self.threshold_veh).min(1.0) * (hi - lo)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use greentime_scenario::Scenario;

    #[test]
    fn actuated_follows_eq2() {
        let s = Scenario::default_scenario();
        // controlled lanes: N2C_0 N2C_1 E2C_0..3 S2C_0 S2C_1 W2C_0..3; phase 0 serves E2C_0-2, W2C_0-2
        let r = LaneReading::of_halting(&[9, 9, 5, 5, 5, 9, 9, 9, 5, 5, 5, 9]);
        let d = Decision {
            time_s: 0,
            phase: 0,
            green_elapsed_s: 0,
            readings: &r,
            downstream: &[],
            since_last_green_s: 0.0,
            plan: &s.signal,
        };
        assert_eq!(d.served_halting(), 30);
        let mut a = Actuated {
            threshold_veh: 50.0,
        };
        assert!((a.green_s(&d) - (15.0 + 30.0 / 50.0 * 45.0)).abs() < 1e-12);
        let d2 = Decision { phase: 1, ..d };
        // phase 1 serves E2C_3 and W2C_3: Q = 18
        assert!((a.green_s(&d2) - (15.0 + 18.0 / 50.0 * 45.0)).abs() < 1e-12);
        let mut saturated = Actuated {
            threshold_veh: 10.0,
        };
        assert_eq!(saturated.green_s(&d), 60.0);
    }
}
