//! Every baseline a learned controller is compared with (`evaluate --baselines all`): the
//! classical controllers, each with its parameter tuned on the average weekday as
//! `tune-actuated` does (actuated's and max-pressure's T, gap-actuation's max gap), the study's
//! untuned ones, and the lookahead controllers — the sampled (deployable) one and the
//! clairvoyant one, the floor — with the tuned gap-actuation as their base.

use std::sync::Arc;

use anyhow::Result;
use greentime_control::{Actuated, Controller, FixedTime, GapActuated, MaxPressure};
use greentime_lookahead::{Arrivals, BaseFactory, LookaheadConfig};
use greentime_scenario::DaySpec;
use indicatif::ProgressBar;
use serde::Serialize;

use crate::evaluate::{NamedController, ThresholdRule, any_seed, best_threshold, grid_search};
use crate::run::Inputs;

/// The grids the parameters are tuned over (those of the `tune-*` commands).
pub const ACTUATED_GRID: [f64; 12] = [
    10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 75.0, 100.0, 150.0, 200.0, 300.0, 500.0,
];
/// Max gaps tried, s.
pub const GAP_GRID: [f64; 7] = [1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0];
/// Seeds the tuning runs on (the evaluation seeds of the study).
pub const TUNING_SEEDS: [u64; 5] = [0, 1, 2, 3, 4];
/// Futures of the sampled lookahead.
pub const SAMPLED_FUTURES: u32 = 4;

/// The tuned parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Tuned {
    /// The actuated rule's T, vehicles.
    pub actuated_t_veh: f64,
    /// Max-pressure's T, vehicles.
    pub pressure_t_veh: f64,
    /// Gap-actuation's max gap, s.
    pub max_gap_s: f64,
}

/// Tunes each rule on the average weekday of `inputs`' counts (on `inputs` themselves for a
/// scenario driven by route files), native engine, [`TUNING_SEEDS`].
pub fn tune(inputs: &Inputs, progress: Option<&ProgressBar>) -> Result<Tuned> {
    let on = if inputs.routes.is_some() {
        inputs.clone()
    } else {
        inputs.with_day(DaySpec::AverageWeekday, 1.0)
    };
    let best = |rule, grid: &[f64]| -> Result<f64> {
        let runs = grid_search(rule, grid, &on, &TUNING_SEEDS, progress)?;
        Ok(best_threshold(grid, &runs))
    };
    Ok(Tuned {
        actuated_t_veh: best(ThresholdRule::Actuated, &ACTUATED_GRID)?,
        pressure_t_veh: best(ThresholdRule::MaxPressure, &ACTUATED_GRID)?,
        max_gap_s: best(ThresholdRule::GapActuated, &GAP_GRID)?,
    })
}

/// Runs the tuning makes (for a progress bar).
pub fn tuning_runs() -> u64 {
    ((2 * ACTUATED_GRID.len() + GAP_GRID.len()) * TUNING_SEEDS.len()) as u64
}

/// Every baseline, named as in tables: the study's fixed-time and actuated (T = 50), the tuned
/// classical controllers, Webster's plans, and the two lookaheads over the tuned gap-actuation.
pub fn all(inputs: &Inputs, tuned: Tuned) -> Result<Vec<NamedController>> {
    let green_s = f64::from(inputs.scenario.signal.fixed_green_s);
    let webster = inputs.webster()?;
    let Tuned {
        actuated_t_veh,
        pressure_t_veh,
        max_gap_s,
    } = tuned;
    let base: BaseFactory = Arc::new(move || Box::new(GapActuated { max_gap_s }));
    let lookahead = |arrivals: Arrivals| -> crate::evaluate::ControllerFactory {
        let (inputs, base) = (inputs.clone(), base.clone());
        Box::new(move |seed| {
            let config = LookaheadConfig {
                arrivals,
                ..LookaheadConfig::default()
            };
            let la = crate::lookahead::lookahead(&inputs, seed, base.clone(), config)?;
            Ok(Box::new(la) as Box<dyn Controller>)
        })
    };
    Ok(vec![
        (
            "fixed".into(),
            any_seed(move || Box::new(FixedTime { green_s })),
        ),
        (
            "actuated".into(),
            any_seed(|| {
                Box::new(Actuated {
                    threshold_veh: 50.0,
                })
            }),
        ),
        (
            format!("actuated (T = {actuated_t_veh} tuned)"),
            any_seed(move || {
                Box::new(Actuated {
                    threshold_veh: actuated_t_veh,
                })
            }),
        ),
        (
            "webster".into(),
            any_seed(move || Box::new(webster.clone())),
        ),
        (
            format!("max-pressure (T = {pressure_t_veh} tuned)"),
            any_seed(move || {
                Box::new(MaxPressure {
                    threshold_veh: pressure_t_veh,
                })
            }),
        ),
        (
            format!("gap-actuated (max gap {max_gap_s} s tuned)"),
            any_seed(move || Box::new(GapActuated { max_gap_s })),
        ),
        (
            "lookahead-sampled".into(),
            lookahead(Arrivals::Sampled {
                futures: SAMPLED_FUTURES,
                seed: 0,
            }),
        ),
        (
            "floor (lookahead-clairvoyant)".into(),
            lookahead(Arrivals::Clairvoyant),
        ),
    ])
}
