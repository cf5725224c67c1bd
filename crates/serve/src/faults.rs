//! Sensing faults the field rig injects into its readings: loss, latency, duplicates,
//! reordering, corruption, noise and failed detectors — each drawn from the rig's seed, so a
//! run repeats exactly.

use rand::{Rng, RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use serde::Serialize;

use crate::schema::Outgoing;

/// A lane whose detector fails, from `from_s` until `until_s` (simulation time).
#[derive(Debug, Clone, PartialEq)]
pub struct FailedLane {
    /// The lane's SUMO id.
    pub lane: String,
    /// When it fails, s.
    pub from_s: u32,
    /// When it works again, s.
    pub until_s: u32,
}

impl std::str::FromStr for FailedLane {
    type Err = String;
    /// `LANE` (failed all run) or `LANE@FROM-UNTIL` (s).
    fn from_str(s: &str) -> Result<FailedLane, String> {
        let (lane, window) = match s.split_once('@') {
            None => (s, None),
            Some((l, w)) => (l, Some(w)),
        };
        if lane.is_empty() {
            return Err(format!("`{s}`: no lane; expected LANE or LANE@FROM-UNTIL"));
        }
        let (from_s, until_s) = match window {
            None => (0, u32::MAX),
            Some(w) => {
                let bad = || {
                    format!("`{s}`: expected LANE@FROM-UNTIL in seconds, e.g. E2C_1@21600-43200")
                };
                let (a, b) = w.split_once('-').ok_or_else(bad)?;
                let (a, b): (u32, u32) =
                    (a.parse().map_err(|_| bad())?, b.parse().map_err(|_| bad())?);
                if b <= a {
                    return Err(bad());
                }
                (a, b)
            }
        };
        Ok(FailedLane {
            lane: lane.to_string(),
            from_s,
            until_s,
        })
    }
}

/// The faults to inject.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Faults {
    /// Probability that a reading is lost.
    pub drop: f64,
    /// Latency of every reading, ms (rounded up to whole seconds of simulation time).
    pub delay_ms: u32,
    /// Probability that a reading is sent twice.
    pub duplicate: f64,
    /// Probability that a reading is held back behind the next one.
    pub reorder: f64,
    /// Probability that a reading is corrupted (one of several corruptions, drawn).
    pub corrupt: f64,
    /// Relative noise on the counts and waiting times: each reading's values are scaled by a
    /// factor drawn uniformly from [1 − noise, 1 + noise] (the same factor for a lane's counts,
    /// so halting ≤ vehicles stays true).
    pub noise: f64,
    /// Detectors that fail.
    pub failed: Vec<FailedLane>,
}

impl Faults {
    /// Whether no fault is injected: the rig then runs in lock-step and decides as offline.
    pub fn none(&self) -> bool {
        *self == Faults::default()
    }

    /// The latency in whole seconds of simulation time.
    pub fn delay_s(&self) -> u32 {
        self.delay_ms.div_ceil(1000)
    }

    /// Checks the probabilities and the noise.
    pub fn check(&self) -> Result<(), String> {
        for (name, p) in [
            ("--drop", self.drop),
            ("--duplicate", self.duplicate),
            ("--reorder", self.reorder),
            ("--corrupt", self.corrupt),
        ] {
            if !(0.0..=1.0).contains(&p) {
                return Err(format!("{name}: {p} is not a probability in [0, 1]"));
            }
        }
        if !(0.0..1.0).contains(&self.noise) {
            return Err(format!("--noise: {} is not in [0, 1)", self.noise));
        }
        Ok(())
    }
}

/// What was injected, counted.
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct Injected {
    /// Readings produced (one per second).
    pub readings: u64,
    /// Lost.
    pub dropped: u64,
    /// Sent twice.
    pub duplicated: u64,
    /// Held back behind the next.
    pub reordered: u64,
    /// Corrupted.
    pub corrupted: u64,
}

/// The random draws of the faults.
pub struct Injector {
    faults: Faults,
    rng: Pcg64Mcg,
    /// A reading held back to be sent after the next.
    held: Option<Outgoing>,
    /// Counts of what was injected.
    pub injected: Injected,
}

/// The corruptions, drawn uniformly.
const CORRUPTIONS: usize = 8;

impl Injector {
    /// Injects `faults`, drawing from `seed`.
    pub fn new(faults: Faults, seed: u64) -> Injector {
        Injector {
            faults,
            rng: Pcg64Mcg::seed_from_u64(greentime_scenario::mix_seed(seed, 15)),
            held: None,
            injected: Injected::default(),
        }
    }

    /// The faults.
    pub fn faults(&self) -> &Faults {
        &self.faults
    }

    /// Whether `lane`'s detector has failed at `time_s`.
    pub fn failed(&self, lane: &str, time_s: u32) -> bool {
        self.faults
            .failed
            .iter()
            .any(|f| f.lane == lane && (f.from_s..f.until_s).contains(&time_s))
    }

    /// The noise factor of one lane's values.
    pub fn noise_factor(&mut self) -> f64 {
        if self.faults.noise == 0.0 {
            return 1.0;
        }
        let n = self.faults.noise;
        1.0 + self.rng.random_range(-n..=n)
    }

    /// The payloads to send for one reading (none when lost, two when duplicated, a held one
    /// after it when reordered), corrupted as drawn.
    pub fn payloads(&mut self, payload: Outgoing) -> Vec<Outgoing> {
        self.injected.readings += 1;
        let f = &self.faults;
        let (drop, dup, reorder, corrupt) = (f.drop, f.duplicate, f.reorder, f.corrupt);
        if drop > 0.0 && self.rng.random::<f64>() < drop {
            self.injected.dropped += 1;
            return self.held.take().into_iter().collect();
        }
        let payload = if corrupt > 0.0 && self.rng.random::<f64>() < corrupt {
            self.injected.corrupted += 1;
            Outgoing::Bytes(corrupted(payload.into_bytes(), &mut self.rng))
        } else {
            payload
        };
        let mut out = Vec::new();
        if reorder > 0.0 && self.held.is_none() && self.rng.random::<f64>() < reorder {
            self.injected.reordered += 1;
            self.held = Some(payload);
            return out;
        }
        if dup > 0.0 && self.rng.random::<f64>() < dup {
            self.injected.duplicated += 1;
            out.push(payload.clone());
        }
        out.push(payload);
        out.extend(self.held.take());
        out
    }
}

/// One corruption of a reading's JSON.
fn corrupted(payload: Vec<u8>, rng: &mut impl Rng) -> Vec<u8> {
    let kind = rng.random_range(0..CORRUPTIONS);
    match kind {
        // cut short
        0 => payload[..payload.len() / 2].to_vec(),
        // a byte that is not UTF-8
        1 => {
            let mut b = payload;
            let i = b.len() / 3;
            b[i] = 0xff;
            b
        }
        _ => {
            let mut v: serde_json::Value =
                serde_json::from_slice(&payload).expect("the rig writes JSON");
            let lane = &mut v["lanes"][0];
            match kind {
                2 => lane["halting"] = "NaN".into(),
                3 => lane["halting"] = (-3).into(),
                4 => lane["halting"] = 99_999.into(),
                5 => lane["lane"] = format!("?{}", lane["lane"].as_str().unwrap_or("")).into(),
                6 => v["v"] = 7.into(),
                _ => v["seq"] = "x".into(),
            }
            serde_json::to_vec(&v).expect("a JSON value serializes")
        }
    }
}
