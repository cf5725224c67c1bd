//! The study's published numbers, the one place the reproduction's report takes them from (its
//! table cells and the sentences that compare against them alike).
//!
//! They come from the study's confidential Kuwait data; the reproduction runs the synthetic
//! default week, so only the relative gaps compare.

use greentime_scenario::Day;

use crate::experiments::Row;

/// One published value for each of the study's three controllers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ByController {
    /// Fixed-time, 30 s greens.
    pub fixed: f64,
    /// The study's actuated rule, T = 50.
    pub actuated: f64,
    /// The study's PPO policy.
    pub ppo: f64,
}

impl ByController {
    /// The study's value for `row` (none for the rows the study does not have).
    pub fn of(&self, row: Row) -> Option<f64> {
        match row {
            Row::Fixed => Some(self.fixed),
            Row::Actuated => Some(self.actuated),
            Row::Ppo => Some(self.ppo),
            Row::PpoStudyForm => None,
        }
    }
}

/// Experiment 1, the average weekday (the study's Table II).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Experiment1 {
    /// Delay, s/veh.
    pub delay_s_per_veh: ByController,
    /// CO2, g/veh.
    pub co2_g_per_veh: ByController,
    /// Fuel, g/veh.
    pub fuel_g_per_veh: ByController,
}

/// Experiment 1's published numbers.
pub const EXP1: Experiment1 = Experiment1 {
    delay_s_per_veh: ByController {
        fixed: 50.69,
        actuated: 41.52,
        ppo: 27.22,
    },
    co2_g_per_veh: ByController {
        fixed: 261.2,
        actuated: 236.3,
        ppo: 200.4,
    },
    fuel_g_per_veh: ByController {
        fixed: 83.3,
        actuated: 75.4,
        ppo: 63.9,
    },
};

/// Experiment 2's delays (s/veh) by demand scale: the weekday policy at ±15% demand.
pub const EXP2_DELAY_S_PER_VEH: [(f64, ByController); 2] = [
    (
        0.85,
        ByController {
            fixed: 43.34,
            actuated: 35.75,
            ppo: 26.31,
        },
    ),
    (
        1.15,
        ByController {
            fixed: 52.11,
            actuated: 46.78,
            ppo: 29.43,
        },
    ),
];

/// Experiment 3's delays (s/veh) by day: the policy trained on the five weekdays.
pub const EXP3_DELAY_S_PER_VEH: [(Day, ByController); 2] = [
    (
        Day::Fri,
        ByController {
            fixed: 44.47,
            actuated: 34.67,
            ppo: 25.94,
        },
    ),
    (
        Day::Sat,
        ByController {
            fixed: 48.56,
            actuated: 40.19,
            ppo: 26.61,
        },
    ),
];

/// Experiment 4's delays (s/veh, averaged over demand ×0.85, ×1.0, ×1.15; the study's Table
/// III) of each reward variant, in the study's table order.
pub const EXP4_VARIANT_DELAY_S_PER_VEH: [(&str, f64); 4] = [
    ("full", 27.81),
    ("no-waiting", 30.67),
    ("no-queue", 32.67),
    ("none", 76.61),
];

/// Experiment 4's delay (s/veh) of fixed-time, averaged as the variants'.
pub const EXP4_FIXED_DELAY_S_PER_VEH: f64 = 49.11;

/// Experiment 4's delay (s/veh) of the actuated rule, averaged as the variants'.
pub const EXP4_ACTUATED_DELAY_S_PER_VEH: f64 = 41.88;

/// Experiment 4's published variant delay of `variant`.
pub fn exp4_variant_delay_s(variant: &str) -> Option<f64> {
    EXP4_VARIANT_DELAY_S_PER_VEH
        .iter()
        .find(|(v, _)| *v == variant)
        .map(|(_, d)| *d)
}

/// The study's ablation ordering, best first, as the report words it: `a < b`, or `a ≪ b` when
/// `b`'s delay is more than twice `a`'s.
pub fn exp4_ordering() -> String {
    let mut order = EXP4_VARIANT_DELAY_S_PER_VEH.to_vec();
    order.sort_by(|a, b| a.1.total_cmp(&b.1));
    let mut out = order[0].0.to_string();
    for w in order.windows(2) {
        out += if w[1].1 > 2.0 * w[0].1 {
            " ≪ "
        } else {
            " < "
        };
        out += w[1].0;
    }
    out
}
