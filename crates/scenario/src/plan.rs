//! The signal plan: green phases in a fixed order, each followed by its transition (yellow, then
//! all-red where the program has one), with per-phase green bounds and the program's own greens.

use serde::{Deserialize, Serialize};

/// The study's signal defaults, used where a scenario file does not say otherwise.
pub mod defaults {
    /// Yellow after every green, s.
    pub const YELLOW_S: u32 = 3;
    /// All-red after the yellow, s (none in the study).
    pub const ALL_RED_S: u32 = 0;
    /// Shortest green a controller may choose, s.
    pub const MIN_GREEN_S: u32 = 15;
    /// Longest green a controller may choose, s.
    pub const MAX_GREEN_S: u32 = 60;
    /// The fixed-time controller's green, s.
    pub const FIXED_GREEN_S: u32 = 30;
    /// Upstream detectors lie this many seconds of travel at the speed limit before the stop
    /// line (SUMO's actuated `detector-gap`).
    pub const DETECTOR_GAP_S: f64 = 2.0;
}

/// A fixed-duration signal state after a green: a yellow, an all-red, or any other state the
/// program runs between two greens.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stage {
    /// SUMO state string, one character per link index.
    pub state: String,
    /// How long the state is shown, s.
    pub duration_s: u32,
}

/// One green phase of the cycle, followed by its transition.
#[derive(Debug, Clone, PartialEq)]
pub struct Phase {
    /// A name for tables and messages.
    pub name: String,
    /// SUMO state string during the green, one character per link index.
    pub green: String,
    /// The states shown after the green, in order (zero-length stages are left out).
    pub transition: Vec<Stage>,
    /// Shortest green a controller may give the phase, s.
    pub min_green_s: u32,
    /// Longest green a controller may give the phase, s.
    pub max_green_s: u32,
    /// The green the signal program gives the phase (what `--controller program` runs), s.
    pub program_green_s: u32,
    /// Positions in [`crate::Scenario::controlled_lanes`] of the lanes this phase serves (a
    /// green link).
    pub served_lanes: Vec<usize>,
    /// Positions in [`crate::Scenario::outgoing_lanes`] of the lanes its green links lead to.
    pub downstream_lanes: Vec<usize>,
}

impl Phase {
    /// Seconds from the end of the green to the next phase's green.
    pub fn transition_s(&self) -> u32 {
        self.transition.iter().map(|s| s.duration_s).sum()
    }

    /// The state shown right after the green (the yellow), or the green itself when the phase
    /// has no transition.
    pub fn yellow(&self) -> &str {
        self.transition.first().map_or(&self.green, |s| &s.state)
    }
}

/// Where the signal program stands when a run begins (SUMO's offset applied to the begin
/// time): in phase `phase`, `into_s` seconds after that phase's green started (past the green
/// when `into_s` ≥ its program green: in its transition).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ProgramStart {
    /// Index into [`SignalPlan::phases`].
    pub phase: usize,
    /// Seconds since the phase's green started.
    pub into_s: u32,
}

/// The signal plan: a fixed phase order, per-phase bounds and transitions.
#[derive(Debug, Clone, PartialEq)]
pub struct SignalPlan {
    /// The green phases in cycle order.
    pub phases: Vec<Phase>,
    /// The fixed-time controller's green, s.
    pub fixed_green_s: u32,
    /// The program's time shift, s (SUMO's `offset`).
    pub offset_s: i64,
}

impl SignalPlan {
    /// The program's cycle, s: every program green and transition.
    pub fn cycle_s(&self) -> u32 {
        self.phases
            .iter()
            .map(|p| p.program_green_s + p.transition_s())
            .sum()
    }

    /// The widest green bounds of any phase, s: (the least minimum, the largest maximum). A
    /// green chosen for every phase alike is clamped to each phase's own bounds.
    pub fn green_bounds_s(&self) -> (u32, u32) {
        let lo = self.phases.iter().map(|p| p.min_green_s).min().unwrap_or(1);
        let hi = self
            .phases
            .iter()
            .map(|p| p.max_green_s)
            .max()
            .unwrap_or(lo);
        (lo, hi)
    }

    /// Total transition time of one cycle, s (Webster's lost time).
    pub fn lost_time_s(&self) -> u32 {
        self.phases.iter().map(Phase::transition_s).sum()
    }

    /// Where the program stands at `begin_s`: SUMO starts a static program's cycle at time
    /// `offset` (and every cycle length before and after it).
    pub fn start_at(&self, begin_s: u32) -> ProgramStart {
        let cycle = i64::from(self.cycle_s());
        if cycle == 0 {
            return ProgramStart::default();
        }
        let mut t = (i64::from(begin_s) - self.offset_s).rem_euclid(cycle) as u32;
        for (phase, p) in self.phases.iter().enumerate() {
            let length = p.program_green_s + p.transition_s();
            if t < length {
                return ProgramStart { phase, into_s: t };
            }
            t -= length;
        }
        ProgramStart::default()
    }
}
