//! Gap-based actuation, the extend-on-demand rule of practice (SUMO's `actuated` type).

use greentime_simulator::Sensors;

use crate::controllers::{Controller, Decision};

/// Each green runs its minimum, then is extended one second at a time while a vehicle has been
/// over the upstream detector of a lane it serves within the last `max_gap_s` (the headway at
/// the detector is shorter than the max gap), up to the plan's maximum. The detectors lie the
/// scenario's `detector_gap_s` of travel before the stop lines.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GapActuated {
    /// The longest time gap, s, that still extends the green (SUMO's `max-gap`, 3 s).
    pub max_gap_s: f64,
}

impl Default for GapActuated {
    fn default() -> Self {
        GapActuated { max_gap_s: 3.0 }
    }
}

impl Controller for GapActuated {
    fn name(&self) -> String {
        "gap-actuated".into()
    }

    fn green_s(&mut self, d: &Decision<'_>) -> f64 {
        f64::from(d.phase_plan().min_green_s)
    }

    fn sensors(&self) -> Sensors {
        Sensors {
            detectors: true,
            ..Sensors::default()
        }
    }

    fn extend(&mut self, d: &Decision<'_>) -> bool {
        // SUMO's gap control: extend while the shortest gap on a served lane is below max-gap
        d.plan.phases[d.phase]
            .served_lanes
            .iter()
            .any(|&l| d.readings[l].since_detection_s < self.max_gap_s)
    }
}
