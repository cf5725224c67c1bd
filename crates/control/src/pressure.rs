//! Max-pressure, adapted to the study's fixed phase order.

use greentime_simulator::Sensors;

use crate::controllers::{Controller, Decision};

/// At each green start the phase's pressure P is its upstream halting vehicles (on the lanes it
/// serves) minus the vehicles on the lanes its green links lead to (downstream occupancy), and
/// the green grows with it: g = G_min + clamp(P / T, 0, 1)·(G_max − G_min). Each lane counts
/// once, however many of the phase's links use it. With a fixed phase order the pressure can
/// only set how long a phase runs, not which runs next (Varaiya's max-pressure picks the phase
/// of highest pressure); T, in vehicles, is tuned by `tune-max-pressure`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MaxPressure {
    /// T: the pressure, in vehicles, at which the green reaches its maximum.
    pub threshold_veh: f64,
}

impl MaxPressure {
    /// The pressure of the phase about to be served, vehicles.
    pub fn pressure(d: &Decision<'_>) -> f64 {
        let phase = &d.plan.phases[d.phase];
        let downstream: u32 = phase
            .downstream_lanes
            .iter()
            .map(|&l| d.downstream[l].vehicles)
            .sum();
        f64::from(d.served_halting()) - f64::from(downstream)
    }
}

impl Controller for MaxPressure {
    fn name(&self) -> String {
        "max-pressure".into()
    }

    fn sensors(&self) -> Sensors {
        Sensors {
            outgoing: true,
            ..Sensors::default()
        }
    }

    fn green_s(&mut self, d: &Decision<'_>) -> f64 {
        let p = d.phase_plan();
        let (lo, hi) = (f64::from(p.min_green_s), f64::from(p.max_green_s));
        lo + (Self::pressure(d) / self.threshold_veh).clamp(0.0, 1.0) * (hi - lo)
    }
}
