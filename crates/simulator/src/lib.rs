//! # greentime-simulator
//!
//! The one interface between controllers and simulators: [`Simulator`] (set the signal state,
//! advance one second, read per-lane detectors), implemented by the native engine and the SUMO
//! backend alike, and [`MetricsRecorder`], the single implementation of the study's metrics that
//! both backends feed.

mod metrics;

pub use metrics::{HourMetrics, Metrics, MetricsRecorder};

/// Detector readings of one controlled lane after the last step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LaneReading {
    /// Vehicles on the lane with speed < 0.1 m/s (SUMO `getLastStepHaltingNumber`).
    pub halting: u32,
    /// Sum of the current waiting times of the lane's vehicles, s (SUMO `lane.getWaitingTime`).
    pub waiting_s: f64,
    /// Vehicles whose front is on the lane.
    pub vehicles: u32,
    /// Running count of vehicles that crossed the lane's stop line since the start.
    pub crossed: u64,
}

/// What one simulation step did, network-wide.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepStats {
    /// Vehicles in the network (all lanes) with speed < 0.1 m/s after the step.
    pub halting: u32,
    /// Vehicles inserted during the step.
    pub departed: u32,
    /// Vehicles that reached the end of their route during the step.
    pub arrived: u32,
}

/// Emission totals over the vehicles that arrived within the horizon.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct EmissionTotals {
    pub arrived: u64,
    pub co2_mg: f64,
    pub fuel_mg: f64,
}

/// A simulator failure: the message says what happened and, where it can, how to fix it.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct SimError(pub String);

/// A traffic simulation with one signalised junction, stepped one second at a time.
pub trait Simulator {
    /// SUMO ids of the lanes [`Simulator::readings`] reports on (the controlled incoming lanes).
    fn lane_ids(&self) -> Vec<String>;
    /// Sets the junction's signal state, one SUMO character (`G g y r`) per link index.
    fn set_signal(&mut self, state: &str) -> Result<(), SimError>;
    /// Advances one 1-s step.
    fn step(&mut self) -> Result<StepStats, SimError>;
    /// Seconds simulated so far (steps executed).
    fn time_s(&self) -> u32;
    /// Per-lane detector readings after the last step, in [`Simulator::lane_ids`] order.
    fn readings(&self) -> &[LaneReading];
    /// Ends the run and returns the emission totals of arrived vehicles.
    fn finish(&mut self) -> Result<EmissionTotals, SimError>;
}

impl<T: Simulator + ?Sized> Simulator for &mut T {
    fn lane_ids(&self) -> Vec<String> {
        (**self).lane_ids()
    }
    fn set_signal(&mut self, state: &str) -> Result<(), SimError> {
        (**self).set_signal(state)
    }
    fn step(&mut self) -> Result<StepStats, SimError> {
        (**self).step()
    }
    fn time_s(&self) -> u32 {
        (**self).time_s()
    }
    fn readings(&self) -> &[LaneReading] {
        (**self).readings()
    }
    fn finish(&mut self) -> Result<EmissionTotals, SimError> {
        (**self).finish()
    }
}

impl<T: Simulator + ?Sized> Simulator for Box<T> {
    fn lane_ids(&self) -> Vec<String> {
        (**self).lane_ids()
    }
    fn set_signal(&mut self, state: &str) -> Result<(), SimError> {
        (**self).set_signal(state)
    }
    fn step(&mut self) -> Result<StepStats, SimError> {
        (**self).step()
    }
    fn time_s(&self) -> u32 {
        (**self).time_s()
    }
    fn readings(&self) -> &[LaneReading] {
        (**self).readings()
    }
    fn finish(&mut self) -> Result<EmissionTotals, SimError> {
        (**self).finish()
    }
}
