//! The arrival process: Poisson arrivals per flow at the demand's piecewise-constant rates, from
//! one seeded stream. Both simulators take their vehicles from it, so that a native run and a
//! SUMO run with the same seed see exactly the same departures (common random numbers).

use rand::SeedableRng;
use rand_distr::{Distribution, Exp};
use rand_pcg::Pcg64Mcg;

use crate::demand::Demand;

/// One vehicle's arrival: it departs (joins its lane's insertion queue) at step `time_s`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Arrival {
    /// The step at which the vehicle departs, s.
    pub time_s: u32,
    /// Index into [`Demand::flows`].
    pub flow: usize,
}

#[derive(Debug, Clone, Copy)]
struct Clock {
    interval: usize,
    next_s: f64,
}

/// Generates arrivals step by step.
#[derive(Debug, Clone)]
pub struct ArrivalStream {
    demand: Demand,
    clocks: Vec<Clock>,
    rng: Pcg64Mcg,
    /// The earliest pending arrival of any flow (lets idle steps return at once).
    next_s: f64,
}

impl ArrivalStream {
    /// The arrivals of the run with seed `seed` (the stream is derived from it, independent of
    /// the simulators' own streams).
    pub fn new(demand: Demand, seed: u64) -> ArrivalStream {
        let mut s = ArrivalStream {
            clocks: vec![
                Clock {
                    interval: 0,
                    next_s: f64::INFINITY
                };
                demand.flows.len()
            ],
            demand,
            rng: Pcg64Mcg::seed_from_u64(crate::mix_seed(seed, 1)),
            next_s: f64::NEG_INFINITY,
        };
        for f in 0..s.clocks.len() {
            s.start_interval(f, 0);
        }
        s.next_s = s
            .clocks
            .iter()
            .map(|c| c.next_s)
            .fold(f64::INFINITY, f64::min);
        s
    }

    /// The demand the arrivals are drawn from.
    pub fn demand(&self) -> &Demand {
        &self.demand
    }

    /// Restarts flow `f` at interval `iv` (memoryless: a fresh draw per interval is exact).
    fn start_interval(&mut self, f: usize, mut iv: usize) {
        while iv < self.demand.intervals.len() {
            let interval = &self.demand.intervals[iv];
            let rate = interval.rate_vps[f];
            if rate > 0.0 {
                let t = f64::from(interval.start_s)
                    + Exp::new(rate).expect("positive rate").sample(&mut self.rng);
                if t < f64::from(interval.end_s) {
                    self.clocks[f] = Clock {
                        interval: iv,
                        next_s: t,
                    };
                    return;
                }
            }
            iv += 1;
        }
        self.clocks[f] = Clock {
            interval: iv,
            next_s: f64::INFINITY,
        };
    }

    /// Appends to `out` the flows of the arrivals that depart at step `t` (those at continuous
    /// times in (t − 1, t]: an arrival departs at the first whole step at or after it), in flow
    /// order. Steps must be asked in increasing order.
    pub fn arrivals_at(&mut self, t: u32, out: &mut Vec<usize>) {
        let now = f64::from(t);
        if now < self.next_s {
            return;
        }
        for f in 0..self.clocks.len() {
            while self.clocks[f].next_s <= now {
                out.push(f);
                let Clock { interval, next_s } = self.clocks[f];
                let iv = &self.demand.intervals[interval];
                let gap = Exp::new(iv.rate_vps[f])
                    .expect("positive rate")
                    .sample(&mut self.rng);
                if next_s + gap < f64::from(iv.end_s) {
                    self.clocks[f].next_s = next_s + gap;
                } else {
                    self.start_interval(f, interval + 1);
                }
            }
        }
        self.next_s = self
            .clocks
            .iter()
            .map(|c| c.next_s)
            .fold(f64::INFINITY, f64::min);
    }

    /// Redraws every arrival after `now_s` from a stream seeded by `seed`, at the same rates:
    /// each flow's pending arrival is replaced by a fresh exponential gap from `now_s` (or from
    /// its interval's start, if that is later) — exact for a Poisson process, which has no
    /// memory. The arrivals at or before `now_s` stay as they were.
    pub fn resample_after(&mut self, now_s: f64, seed: u64) {
        self.rng = Pcg64Mcg::seed_from_u64(crate::mix_seed(seed, 1));
        for f in 0..self.clocks.len() {
            let iv = self.clocks[f].interval;
            let Some(interval) = self.demand.intervals.get(iv) else {
                continue;
            };
            let from_s = now_s.max(f64::from(interval.start_s));
            let rate = interval.rate_vps[f];
            let t = if rate > 0.0 {
                from_s + Exp::new(rate).expect("positive rate").sample(&mut self.rng)
            } else {
                f64::INFINITY
            };
            if t < f64::from(interval.end_s) {
                self.clocks[f].next_s = t;
            } else {
                self.start_interval(f, iv + 1);
            }
        }
        self.next_s = self
            .clocks
            .iter()
            .map(|c| c.next_s)
            .fold(f64::INFINITY, f64::min);
    }

    /// Every arrival departing before `horizon_s`.
    pub fn collect(mut self, horizon_s: u32) -> Vec<Arrival> {
        let mut out = Vec::new();
        let mut flows = Vec::new();
        for t in 0..horizon_s {
            flows.clear();
            self.arrivals_at(t, &mut flows);
            out.extend(flows.iter().map(|&flow| Arrival { time_s: t, flow }));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Counts, DaySpec, Scenario};

    #[test]
    fn counts_match_the_rates_and_seeds_repeat() {
        let s = Scenario::default_scenario();
        let c = Counts::default_counts(&s);
        let p = c.profile(DaySpec::AverageWeekday, || 0).unwrap();
        let d = crate::Demand::new(&s, &p, 1.0).unwrap();
        let expected = d.expected_veh(86_400);
        let mut totals = Vec::new();
        for seed in 0..8 {
            let a = ArrivalStream::new(d.clone(), seed).collect(86_400);
            assert!(a.windows(2).all(|w| w[0].time_s <= w[1].time_s));
            totals.push(a.len() as f64);
        }
        let mean = totals.iter().sum::<f64>() / 8.0;
        // Poisson: sd of the 8-seed mean is sqrt(36281 / 8) ≈ 67 vehicles
        assert!(
            (mean - expected).abs() < 4.0 * (expected / 8.0).sqrt(),
            "{mean} vs {expected}"
        );
        let a = ArrivalStream::new(d.clone(), 3).collect(3600);
        assert_eq!(a, ArrivalStream::new(d.clone(), 3).collect(3600));
        assert_ne!(a, ArrivalStream::new(d, 4).collect(3600));
    }
}
