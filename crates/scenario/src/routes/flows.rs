//! When a `<flow>`'s vehicles depart, as SUMO 1.28 generates them (`MSInsertionControl::
//! determineCandidates`, `SUMOVehicleParameter::incrementFlow`): times in whole milliseconds
//! as SUMO keeps them, equidistant flows from `begin`, Poisson flows from `begin` plus a first
//! gap, Bernoulli flows one draw per step; and a `<flow>`'s timing attributes, read with SUMO's
//! rules for which of them go together.

use rand::RngExt;
use rand_pcg::Pcg64Mcg;

use crate::error::ScenarioError;

/// How a flow repeats.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Repetition {
    /// Every `offset_ms` (`period`, `vehsPerHour`, or `number` over begin–end).
    Period {
        /// Time between departures, ms.
        offset_ms: u64,
    },
    /// One Bernoulli draw per 1-s step (`probability`).
    Probability(f64),
    /// Exponential gaps of rate `rate_vps` (`period="exp(λ)"`).
    Exp {
        /// Departures per second.
        rate_vps: f64,
    },
}

/// A flow's timing, resolved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlowTiming {
    /// `begin`, ms.
    pub begin_ms: u64,
    /// `end`, ms (the run's end when the flow gives none).
    pub end_ms: u64,
    /// `number`, when given.
    pub number: Option<u64>,
    /// How it repeats.
    pub repetition: Repetition,
}

/// SUMO's `TIME2STEPS`: seconds to whole milliseconds, rounded half up.
pub fn to_ms(s: f64) -> u64 {
    (s * 1000.0 + 0.5) as u64
}

/// The departure times (ms) of a flow's vehicles that depart in [`run_begin_ms`,
/// `run_end_ms`), at most `cap` of them (`None` when there would be more).
pub fn departures_ms(
    t: &FlowTiming,
    run_begin_ms: u64,
    run_end_ms: u64,
    cap: usize,
    rng: &mut Pcg64Mcg,
) -> Option<Vec<u64>> {
    let mut out = Vec::new();
    let end = t.end_ms.min(run_end_ms);
    let wanted = t.number.unwrap_or(u64::MAX);
    let push = |out: &mut Vec<u64>, ms: u64| -> bool {
        if ms >= run_begin_ms && ms < run_end_ms {
            if out.len() >= cap {
                return false;
            }
            out.push(ms);
        }
        true
    };
    match t.repetition {
        Repetition::Period { offset_ms } => {
            let offset = offset_ms.max(1);
            let n = match t.number {
                Some(n) => n,
                None => t.end_ms.saturating_sub(t.begin_ms).div_ceil(offset),
            };
            for i in 0..n {
                let ms = t.begin_ms + i * offset;
                if ms >= run_end_ms {
                    break;
                }
                if !push(&mut out, ms) {
                    return None;
                }
            }
        }
        Repetition::Probability(p) => {
            // one draw per step from the first step at or after begin, up to end
            let mut step = t.begin_ms.div_ceil(1000) * 1000;
            let mut count = 0;
            while step < end && count < wanted {
                if rng.random::<f64>() < p {
                    count += 1;
                    if !push(&mut out, step) {
                        return None;
                    }
                }
                step += 1000;
            }
        }
        Repetition::Exp { rate_vps } => {
            let mut ms = t.begin_ms;
            let mut count = 0;
            loop {
                let u: f64 = 1.0 - rng.random::<f64>();
                ms += to_ms(-u.ln() / rate_vps);
                if ms >= end || count >= wanted {
                    break;
                }
                count += 1;
                if !push(&mut out, ms) {
                    return None;
                }
            }
        }
    }
    Some(out)
}

/// A flow's timing, with SUMO's rules for which attributes go together.
pub(super) fn timing(
    n: roxmltree::Node<'_, '_>,
    interval: Option<(u64, u64)>,
    run_begin_ms: u64,
    err: &dyn Fn(String) -> ScenarioError,
) -> Result<FlowTiming, ScenarioError> {
    let id = n.attribute("id").unwrap_or("");
    let secs = |name: &str| -> Result<Option<f64>, ScenarioError> {
        crate::xml::non_negative(n, name)
            .map_err(|v| err(format!("flow `{id}`: {name}=\"{v}\" is not a number >= 0")))
    };
    // SUMO: a flow without `begin` begins with the run
    let begin_ms = secs("begin")?
        .map(to_ms)
        .or(interval.map(|i| i.0))
        .unwrap_or(run_begin_ms);
    let end_ms = secs("end")?
        .map(to_ms)
        .or(interval.map(|i| i.1).filter(|e| *e != u64::MAX));
    let number = n
        .attribute("number")
        .map(|v| {
            v.trim()
                .parse::<u64>()
                .map_err(|_| err(format!("flow `{id}`: number=\"{v}\" is not a count")))
        })
        .transpose()?;
    let period = n.attribute("period");
    let vph = secs("vehsPerHour")?.or(secs("perHour")?);
    let prob = secs("probability")?;
    let given = [period.is_some(), vph.is_some(), prob.is_some()]
        .iter()
        .filter(|x| **x)
        .count();
    if given > 1 {
        return Err(err(format!(
            "flow `{id}` gives more than one of period, vehsPerHour and probability; SUMO allows one"
        )));
    }
    if given == 1 && end_ms.is_some() && number.is_some() && n.attribute("end").is_some() {
        return Err(err(format!(
            "flow `{id}` gives both `end` and `number` with a rate; SUMO allows at most one of them"
        )));
    }
    let repetition = if let Some(p) = period {
        if let Some(rate) = p
            .trim()
            .strip_prefix("exp(")
            .and_then(|r| r.strip_suffix(')'))
        {
            let rate: f64 = rate
                .trim()
                .parse()
                .ok()
                .filter(|r: &f64| r.is_finite() && *r > 0.0)
                .ok_or_else(|| {
                    err(format!(
                        "flow `{id}`: period=\"{p}\": expected exp(rate) with a rate > 0"
                    ))
                })?;
            Repetition::Exp { rate_vps: rate }
        } else {
            let s: f64 = p
                .trim()
                .parse()
                .ok()
                .filter(|s: &f64| s.is_finite() && *s > 0.0)
                .ok_or_else(|| err(format!("flow `{id}`: period=\"{p}\" is not a time > 0")))?;
            Repetition::Period {
                offset_ms: to_ms(s),
            }
        }
    } else if let Some(v) = vph {
        if v <= 0.0 {
            return Err(err(format!("flow `{id}`: vehsPerHour must be > 0")));
        }
        Repetition::Period {
            offset_ms: to_ms(3600.0 / v),
        }
    } else if let Some(p) = prob {
        if !(p > 0.0 && p <= 1.0) {
            return Err(err(format!(
                "flow `{id}`: probability {p} lies outside (0, 1]"
            )));
        }
        Repetition::Probability(p)
    } else {
        let (Some(n_veh), Some(end)) = (number, end_ms) else {
            return Err(err(format!(
                "flow `{id}` needs a rate (period, vehsPerHour or probability) or `number` with `end`"
            )));
        };
        // `number` over begin–end: SUMO divides in whole milliseconds (truncating)
        let offset_ms = end
            .saturating_sub(begin_ms)
            .checked_div(n_veh)
            .map_or(u64::MAX / 4, |o| o.max(1));
        Repetition::Period { offset_ms }
    };
    let end_ms = match (end_ms, number, repetition) {
        (Some(e), _, _) => e,
        (None, Some(k), Repetition::Period { offset_ms }) => begin_ms + k.saturating_mul(offset_ms),
        // no end: SUMO takes the run's end, or 24 h after begin
        _ => u64::MAX,
    };
    Ok(FlowTiming {
        begin_ms,
        end_ms,
        number,
        repetition,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn times(t: FlowTiming) -> Vec<u64> {
        let mut rng = Pcg64Mcg::seed_from_u64(1);
        departures_ms(&t, 0, 1_000_000, 1000, &mut rng).unwrap()
    }

    #[test]
    fn equidistant_flows_as_sumo_generates_them() {
        // begin 100, end 130, period 10 → 100, 110, 120 (nothing at the end)
        let t = FlowTiming {
            begin_ms: 100_000,
            end_ms: 130_000,
            number: None,
            repetition: Repetition::Period { offset_ms: 10_000 },
        };
        assert_eq!(times(t), [100_000, 110_000, 120_000]);
        // begin 0.3, end 10, period 2.5 → 0.3, 2.8, 5.3, 7.8
        let t = FlowTiming {
            begin_ms: 300,
            end_ms: 10_000,
            number: None,
            repetition: Repetition::Period { offset_ms: 2500 },
        };
        assert_eq!(times(t), [300, 2800, 5300, 7800]);
        // vehsPerHour = 7: TIME2STEPS(3600 / 7) = 514286 ms
        assert_eq!(to_ms(3600.0 / 7.0), 514_286);
    }

    #[test]
    fn a_later_run_begin_skips_earlier_vehicles_and_the_cap_holds() {
        let t = FlowTiming {
            begin_ms: 0,
            end_ms: 100_000,
            number: None,
            repetition: Repetition::Period { offset_ms: 10_000 },
        };
        let mut rng = Pcg64Mcg::seed_from_u64(1);
        assert_eq!(
            departures_ms(&t, 25_000, 60_000, 100, &mut rng).unwrap(),
            [30_000, 40_000, 50_000]
        );
        assert!(departures_ms(&t, 0, 100_000, 5, &mut rng).is_none());
    }

    #[test]
    fn random_flows_have_their_rates() {
        let mut rng = Pcg64Mcg::seed_from_u64(7);
        let hour = FlowTiming {
            begin_ms: 0,
            end_ms: 3_600_000,
            number: None,
            repetition: Repetition::Probability(0.1),
        };
        let n = departures_ms(&hour, 0, 3_600_000, 10_000, &mut rng).unwrap();
        // Bernoulli(0.1) per step: 360 ± 18 (1 sd)
        assert!((n.len() as f64 - 360.0).abs() < 4.0 * 18.0, "{}", n.len());
        assert!(n.iter().all(|ms| ms % 1000 == 0));
        let exp = FlowTiming {
            repetition: Repetition::Exp { rate_vps: 0.1 },
            ..hour
        };
        let n = departures_ms(&exp, 0, 3_600_000, 10_000, &mut rng).unwrap();
        assert!((n.len() as f64 - 360.0).abs() < 4.0 * 19.0, "{}", n.len());
        assert!(n[0] > 0, "the first vehicle comes a gap after begin");
        let capped = FlowTiming {
            number: Some(5),
            ..exp
        };
        assert_eq!(
            departures_ms(&capped, 0, 3_600_000, 100, &mut rng)
                .unwrap()
                .len(),
            5
        );
    }
}
