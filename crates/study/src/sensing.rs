//! Experiment 5: sensing faults. Each controller runs behind `serve`'s safety envelope on the
//! field rig (in process), with detector noise, failed detectors, latency or message loss, and
//! its delay is held against its own fault-free run; the share of green time the fallback
//! decided says how often the envelope took over.

use std::time::Duration;

use anyhow::{Context, Result};
use greentime_control::Controller;
use greentime_serve::faults::{FailedLane, Faults, Injector};
use greentime_serve::field::{Direct, run_field};
use greentime_serve::{EnvelopeConfig, Intersection};
use greentime_simulator::Sensors;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use serde::Serialize;

use crate::run::{Inputs, mean_std};

/// Builds a controller for the run with a seed.
pub type SendFactory = Box<dyn Fn(u64) -> Result<Box<dyn Controller + Send>> + Sync>;

/// One sensing fault of the experiment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fault {
    /// None: the reference run, behind the envelope.
    None,
    /// Counts and waiting times scaled by a factor uniform in [1 − x, 1 + x].
    Noise(f64),
    /// This share of the controlled lanes' detectors silent all day (drawn per seed).
    Failed(f64),
    /// Every reading late by this many seconds.
    Latency(u32),
    /// This share of the readings lost.
    Loss(f64),
}

impl Fault {
    /// The experiment's faults, in table order.
    pub const ALL: [Fault; 8] = [
        Fault::None,
        Fault::Noise(0.10),
        Fault::Noise(0.25),
        Fault::Failed(0.10),
        Fault::Failed(0.30),
        Fault::Latency(1),
        Fault::Latency(5),
        Fault::Loss(0.10),
    ];

    /// The fault's name in tables.
    pub fn label(self) -> String {
        let pct = |x: f64| (x * 100.0).round() as u32;
        match self {
            Fault::None => "none".into(),
            Fault::Noise(x) => format!("noise ±{}%", pct(x)),
            Fault::Failed(x) => format!("{}% of lanes failed", pct(x)),
            Fault::Latency(s) => format!("latency {s} s"),
            Fault::Loss(x) => format!("{}% loss", pct(x)),
        }
    }

    /// The injected faults of the run with `seed` on `lanes`.
    fn faults(self, lanes: &[&str], seed: u64) -> Faults {
        match self {
            Fault::None => Faults::default(),
            Fault::Noise(noise) => Faults {
                noise,
                ..Faults::default()
            },
            Fault::Failed(share) => {
                let k = ((share * lanes.len() as f64).round() as usize).max(1);
                let mut order: Vec<&str> = lanes.to_vec();
                let mut rng =
                    rand_pcg::Pcg64Mcg::seed_from_u64(greentime_scenario::mix_seed(seed, 16));
                order.shuffle(&mut rng);
                Faults {
                    failed: order[..k]
                        .iter()
                        .map(|l| FailedLane {
                            lane: l.to_string(),
                            from_s: 0,
                            until_s: u32::MAX,
                        })
                        .collect(),
                    ..Faults::default()
                }
            }
            Fault::Latency(s) => Faults {
                delay_ms: s * 1000,
                ..Faults::default()
            },
            Fault::Loss(drop) => Faults {
                drop,
                ..Faults::default()
            },
        }
    }

    /// The envelope's maximum age: the default, plus the latency a deployment with that
    /// latency would allow for (else every reading is stale and the program decides all day).
    fn max_age_s(self) -> u32 {
        let base = EnvelopeConfig::default().max_age_s;
        match self {
            Fault::Latency(s) => base + s,
            _ => base,
        }
    }
}

/// One controller under one fault, over the seeds.
#[derive(Debug, Clone, Serialize)]
pub struct SensingRow {
    /// The fault.
    pub fault: String,
    /// The controller.
    pub controller: String,
    /// Mean delay, s/veh.
    pub delay_s_per_veh: f64,
    /// Its standard deviation over the seeds, s/veh.
    pub delay_std_s_per_veh: f64,
    /// The mean delay less the controller's fault-free mean, s/veh.
    pub penalty_s_per_veh: f64,
    /// Mean share of green time decided by the fallback (gap-actuated or the program).
    pub fallback_share: f64,
    /// Greens outside their phase's bounds, over every run (always 0).
    pub greens_out_of_bounds: u64,
}

/// Experiment 5's results.
#[derive(Debug, Clone, Serialize, Default)]
pub struct Sensing {
    /// The controllers, in column order.
    pub controllers: Vec<String>,
    /// The faults, in row order.
    pub faults: Vec<String>,
    /// One row per fault and controller (fault-major).
    pub rows: Vec<SensingRow>,
}

/// Runs each controller under each fault of [`Fault::ALL`] on every seed of `inputs` (native
/// engine, in parallel across the cores).
pub fn run_sensing(
    inputs: &Inputs,
    controllers: &[(String, SendFactory)],
    seeds: &[u64],
) -> Result<Sensing> {
    use rayon::prelude::*;
    let lanes = inputs.scenario.controlled_lane_ids();
    let jobs: Vec<(usize, usize, u64)> = (0..Fault::ALL.len())
        .flat_map(|f| {
            (0..controllers.len()).flat_map(move |c| seeds.iter().map(move |&s| (f, c, s)))
        })
        .collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(std::thread::available_parallelism().map_or(1, usize::from))
        .build()?;
    let runs: Vec<Result<(f64, f64, u64)>> = pool.install(|| {
        jobs.par_iter()
            .map(|&(f, c, seed)| {
                let fault = Fault::ALL[f];
                let (name, make) = &controllers[c];
                let engine = inputs.engine(seed, Sensors::ALL)?;
                let cfg = EnvelopeConfig {
                    max_age_s: fault.max_age_s(),
                    ..EnvelopeConfig::default()
                };
                let x = Intersection::new("c", &inputs.scenario, make(seed)?, cfg);
                let run = run_field(
                    engine,
                    &inputs.scenario,
                    "c",
                    Injector::new(fault.faults(&lanes, seed), seed),
                    &mut Direct::new(x),
                    inputs.horizon_s,
                    Duration::ZERO,
                )
                .with_context(|| format!("{name} under {} seed {seed}", fault.label()))?;
                let e = &run.envelope;
                Ok((
                    run.day.metrics.delay_s_per_veh,
                    e.fallback_share,
                    e.greens_out_of_bounds,
                ))
            })
            .collect()
    });
    let runs: Vec<(f64, f64, u64)> = runs.into_iter().collect::<Result<_>>()?;
    let per = controllers.len() * seeds.len();
    let mut rows = Vec::new();
    let mut clean = vec![0.0; controllers.len()];
    for (f, fault) in Fault::ALL.iter().enumerate() {
        for (c, (name, _)) in controllers.iter().enumerate() {
            let at = f * per + c * seeds.len();
            let cell = &runs[at..at + seeds.len()];
            let delays: Vec<f64> = cell.iter().map(|r| r.0).collect();
            let (mean, std) = mean_std(&delays);
            if *fault == Fault::None {
                clean[c] = mean;
            }
            rows.push(SensingRow {
                fault: fault.label(),
                controller: name.clone(),
                delay_s_per_veh: mean,
                delay_std_s_per_veh: std,
                penalty_s_per_veh: mean - clean[c],
                fallback_share: cell.iter().map(|r| r.1).sum::<f64>() / cell.len() as f64,
                greens_out_of_bounds: cell.iter().map(|r| r.2).sum(),
            });
        }
    }
    Ok(Sensing {
        controllers: controllers.iter().map(|c| c.0.clone()).collect(),
        faults: Fault::ALL.iter().map(|f| f.label()).collect(),
        rows,
    })
}
