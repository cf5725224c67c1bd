//! The decision loop: decide at each green start; run the green; run the yellow; next phase.

use std::time::Instant;

use greentime_scenario::SignalPlan;
use greentime_simulator::{HourMetrics, Metrics, MetricsRecorder, SimError, Simulator};
use serde::Serialize;

use crate::controllers::{Controller, Decision};

/// One green decision.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GreenRecord {
    pub time_s: u32,
    pub phase: usize,
    pub green_s: u32,
}

/// The result of a day (or a shorter horizon).
#[derive(Debug, Clone, Serialize)]
pub struct DayRun {
    pub metrics: Metrics,
    pub hourly: Vec<HourMetrics>,
    pub greens: Vec<GreenRecord>,
}

/// Runs `controller` on `sim` for `horizon_s` one-second steps and measures the study's metrics.
/// A green or yellow cut by the horizon ends there.
pub fn run_day(
    sim: &mut dyn Simulator,
    plan: &SignalPlan,
    controller: &mut dyn Controller,
    horizon_s: u32,
) -> Result<DayRun, SimError> {
    let start = Instant::now();
    let mut recorder = MetricsRecorder::new();
    let mut greens = Vec::new();
    let mut last_green_end: Vec<Option<u32>> = vec![None; plan.phases.len()];
    let mut phase = 0;
    let step = |sim: &mut dyn Simulator, rec: &mut MetricsRecorder| -> Result<(), SimError> {
        let t = sim.time_s();
        let stats = sim.step()?;
        rec.record_step(t, &stats, sim.readings());
        Ok(())
    };
    while sim.time_s() < horizon_s {
        let now = sim.time_s();
        let decision = Decision {
            time_s: now,
            phase,
            readings: sim.readings(),
            since_last_green_s: last_green_end[phase].map_or(0.0, |t| f64::from(now - t)),
            plan,
        };
        let wanted = controller.green_s(&decision);
        let green_s = if wanted.is_finite() {
            (wanted.round() as i64).clamp(i64::from(plan.min_green_s), i64::from(plan.max_green_s))
                as u32
        } else {
            return Err(SimError(format!(
                "controller `{}` chose a green of {wanted} s at t = {now} s; expected a finite duration",
                controller.name()
            )));
        };
        recorder.record_green(now, f64::from(green_s));
        greens.push(GreenRecord {
            time_s: now,
            phase,
            green_s,
        });
        sim.set_signal(&plan.phases[phase].green)?;
        for _ in 0..green_s {
            if sim.time_s() >= horizon_s {
                break;
            }
            step(sim, &mut recorder)?;
        }
        last_green_end[phase] = Some(sim.time_s());
        sim.set_signal(&plan.phases[phase].yellow)?;
        for _ in 0..plan.yellow_s {
            if sim.time_s() >= horizon_s {
                break;
            }
            step(sim, &mut recorder)?;
        }
        phase = (phase + 1) % plan.phases.len();
    }
    let emissions = sim.finish()?;
    Ok(DayRun {
        metrics: recorder.finish(&emissions, start.elapsed().as_secs_f64()),
        hourly: recorder.hourly(),
        greens,
    })
}
