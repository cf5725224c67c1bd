//! Webster time-of-day plans: one fixed-time plan per hour of the day from the counts.

use greentime_scenario::{DayProfile, Scenario};
use serde::Serialize;

use crate::controllers::{Controller, Decision};

/// Highest total flow ratio Y for which Webster's formula is used; above it the intersection
/// is oversaturated and the plan takes the longest cycle the green bounds allow.
const Y_SATURATED: f64 = 0.95;

/// The plan of one hour.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HourPlan {
    /// The hour of the day, 0 to 23.
    pub hour: u32,
    /// Critical flow ratio y of each phase: the highest lane flow / saturation flow it serves.
    pub flow_ratios: Vec<f64>,
    /// Y, the sum of the critical flow ratios.
    pub flow_ratio_sum: f64,
    /// Webster's optimum cycle (1.5·L + 5) / (1 − Y), s (infinite when Y ≥ 0.95).
    pub optimum_cycle_s: f64,
    /// The cycle used (see [`split`]), s.
    pub cycle_s: f64,
    /// The green of each phase, s.
    pub greens_s: Vec<f64>,
}

/// Fixed-time plans that switch at the top of each hour, as time-of-day plans do: a green that
/// starts in hour h runs hour h's plan.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Webster {
    /// Lost time per cycle, s: phases × yellow.
    pub lost_time_s: f64,
    /// The plan of each hour, 0 to 23.
    pub plans: Vec<HourPlan>,
}

/// Hourly flows of each controlled lane, veh/h: each movement's count split evenly over its
/// lanes (as the demand does), summed per lane; an hour's rate is its vehicles over 3600 s.
pub fn lane_flows_per_hour(scenario: &Scenario, profile: &DayProfile, scale: f64) -> Vec<Vec<f64>> {
    let mut flows = vec![vec![0.0; scenario.controlled_lanes.len()]; 24];
    for iv in &profile.intervals {
        let length_s = f64::from(iv.end_s.saturating_sub(iv.start_s));
        if length_s <= 0.0 {
            continue;
        }
        // an interval's vehicles go to the hours it covers, in proportion to the overlap
        for (hour, row) in flows.iter_mut().enumerate() {
            let (h0, h1) = (hour as u32 * 3600, (hour as u32 + 1) * 3600);
            let overlap_s = f64::from(iv.end_s.min(h1).saturating_sub(iv.start_s.max(h0)));
            if overlap_s <= 0.0 {
                continue;
            }
            let share = overlap_s / length_s;
            for (m, &veh) in scenario.movements.iter().zip(&iv.veh) {
                for path in &m.paths {
                    if let Some(l) = scenario.controlled_lanes.iter().position(|&c| c == path[0]) {
                        row[l] += veh * share * scale / m.paths.len() as f64;
                    }
                }
            }
        }
    }
    flows
}

impl Webster {
    /// Designs the 24 hourly plans for `scenario` from `profile` at `scale`, with the
    /// saturation flow of each controlled lane (veh/h of green, scenario lane order).
    pub fn design(
        scenario: &Scenario,
        profile: &DayProfile,
        scale: f64,
        saturation_veh_per_h: &[f64],
    ) -> Webster {
        let flows = lane_flows_per_hour(scenario, profile, scale);
        let plan = &scenario.signal;
        let lost_time_s = f64::from(plan.lost_time_s());
        let bounds: Vec<(f64, f64)> = plan
            .phases
            .iter()
            .map(|p| (f64::from(p.min_green_s), f64::from(p.max_green_s)))
            .collect();
        let plans = flows
            .iter()
            .enumerate()
            .map(|(hour, lane_flows)| {
                let critical: Vec<CriticalLane> = plan
                    .phases
                    .iter()
                    .map(|p| {
                        p.served_lanes
                            .iter()
                            .map(|&l| CriticalLane {
                                flow_vps: lane_flows[l] / 3600.0,
                                flow_ratio: lane_flows[l] / saturation_veh_per_h[l],
                            })
                            .fold(
                                CriticalLane {
                                    flow_vps: 0.0,
                                    flow_ratio: 0.0,
                                },
                                |a, b| {
                                    if b.flow_ratio > a.flow_ratio { b } else { a }
                                },
                            )
                    })
                    .collect();
                let flow_ratios: Vec<f64> = critical.iter().map(|c| c.flow_ratio).collect();
                let (cycle_s, optimum_cycle_s, greens_s) = split(&critical, lost_time_s, &bounds);
                HourPlan {
                    hour: hour as u32,
                    flow_ratio_sum: flow_ratios.iter().sum(),
                    flow_ratios,
                    optimum_cycle_s,
                    cycle_s,
                    greens_s,
                }
            })
            .collect();
        Webster { lost_time_s, plans }
    }

    /// The plan in force at `time_s`.
    pub fn plan_at(&self, time_s: u32) -> &HourPlan {
        &self.plans[((time_s / 3600) as usize).min(self.plans.len() - 1)]
    }
}

/// The critical lane of one phase: its flow and flow ratio.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CriticalLane {
    /// Arrivals, veh/s.
    pub flow_vps: f64,
    /// Flow over saturation flow.
    pub flow_ratio: f64,
}

/// Webster's cycle and green split for the phases' critical lanes with lost time `lost_s` and
/// each phase's green bounds (min, max), s.
/// The cycle is Webster's optimum C₀ = (1.5·L + 5) / (1 − Y) with greens (C₀ − L)·yᵢ / Y when
/// those greens all lie in [min, max]. Otherwise the cycle is clamped to the range whose greens
/// can (L + n·min to L + n·max), the effective green C − L is shared in proportion to the yᵢ
/// with a share below the minimum (or above the maximum) held there and the rest re-shared, and
/// the cycle is the one of that range, in whole seconds, with the least delay by Webster's
/// formula (the function C₀ approximately minimises). Returns (cycle used, C₀, greens).
pub fn split(
    critical: &[CriticalLane],
    lost_s: f64,
    bounds: &[(f64, f64)],
) -> (f64, f64, Vec<f64>) {
    let y: Vec<f64> = critical.iter().map(|c| c.flow_ratio).collect();
    let total: f64 = y.iter().sum();
    let optimum = if total < Y_SATURATED {
        (1.5 * lost_s + 5.0) / (1.0 - total)
    } else {
        f64::INFINITY
    };
    if optimum.is_finite() && total > 0.0 {
        let greens: Vec<f64> = y.iter().map(|v| (optimum - lost_s) * v / total).collect();
        if greens
            .iter()
            .zip(bounds)
            .all(|(g, (lo, hi))| (lo..=hi).contains(&g))
        {
            return (optimum, optimum, greens);
        }
    }
    let (c_min, c_max) = (
        lost_s + bounds.iter().map(|b| b.0).sum::<f64>(),
        lost_s + bounds.iter().map(|b| b.1).sum::<f64>(),
    );
    let mut best = (f64::INFINITY, c_max, shares(&y, c_max - lost_s, bounds));
    let mut cycle = c_min;
    while cycle <= c_max + 1e-9 {
        let greens = shares(&y, cycle - lost_s, bounds);
        let delay = webster_delay_s(critical, lost_s + greens.iter().sum::<f64>(), &greens);
        if delay < best.0 {
            best = (delay, cycle, greens);
        }
        cycle += 1.0;
    }
    // the cycle the greens make up (less than the target only when phases without flow sit
    // at the minimum while all others are at the maximum)
    let (_, _, greens) = best;
    (lost_s + greens.iter().sum::<f64>(), optimum, greens)
}

/// `effective_s` shared in proportion to `y` (equally where all are 0), each share within its
/// bounds [minᵢ, maxᵢ]: gᵢ = clamp(k·yᵢ, minᵢ, maxᵢ) with the k that makes them sum to `effective_s`
/// (found by bisection: the sum grows with k), so a share held at a bound gives its excess or
/// shortfall to the others. Outside [n·min, n·max] every share sits at the nearer bound.
fn shares(y: &[f64], effective_s: f64, bounds: &[(f64, f64)]) -> Vec<f64> {
    let n = y.len() as f64;
    let total: f64 = y.iter().sum();
    if total <= 0.0 {
        return bounds
            .iter()
            .map(|&(lo, hi)| (effective_s / n).clamp(lo, hi))
            .collect();
    }
    let at = |k: f64| -> Vec<f64> {
        y.iter()
            .zip(bounds)
            .map(|(&v, &(lo, hi))| (k * v).clamp(lo, hi))
            .collect()
    };
    // at k_hi every phase with flow is at its maximum; phases without flow stay at the minimum
    let k_hi = y
        .iter()
        .zip(bounds)
        .filter(|(v, _)| **v > 0.0)
        .map(|(v, b)| b.1 / v)
        .fold(0.0, f64::max);
    let (mut lo, mut hi) = (0.0, k_hi);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if at(mid).iter().sum::<f64>() < effective_s {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    at(0.5 * (lo + hi))
}

/// Webster's delay (its first two terms), summed over the critical lanes weighted by flow,
/// veh·s/s: per lane C(1 − λ)² / (2(1 − λx)) + x² / (2q(1 − x)), λ = g/C, x = y/λ; infinite
/// when a lane is oversaturated.
pub fn webster_delay_s(critical: &[CriticalLane], cycle_s: f64, greens_s: &[f64]) -> f64 {
    critical
        .iter()
        .zip(greens_s)
        .filter(|(c, _)| c.flow_vps > 0.0)
        .map(|(c, &g)| {
            let lambda = g / cycle_s;
            let x = c.flow_ratio / lambda;
            if x >= 1.0 {
                return f64::INFINITY;
            }
            let uniform = cycle_s * (1.0 - lambda).powi(2) / (2.0 * (1.0 - lambda * x));
            let random = x * x / (2.0 * c.flow_vps * (1.0 - x));
            c.flow_vps * (uniform + random)
        })
        .sum()
}

impl Controller for Webster {
    fn name(&self) -> String {
        "webster".into()
    }

    fn green_s(&mut self, d: &Decision<'_>) -> f64 {
        self.plan_at(d.time_s).greens_s[d.phase]
    }
}
