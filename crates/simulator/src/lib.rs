//! # greentime-simulator
//!
//! The one interface between controllers and simulators: [`Simulator`] (set the signal state,
//! advance one second, read per-lane detectors), implemented by the native engine and the SUMO
//! backend alike, and [`MetricsRecorder`], the single implementation of the study's metrics that
//! both backends feed.

mod metrics;

pub use metrics::{HourMetrics, Metric, Metrics, MetricsRecorder};

/// Detector readings of one controlled lane after the last step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LaneReading {
    /// Vehicles on the lane with speed < 0.1 m/s (SUMO `getLastStepHaltingNumber`).
    pub halting: u32,
    /// Sum of the current waiting times of the lane's vehicles, s (SUMO `lane.getWaitingTime`),
    /// when the simulator has [`Sensors::waiting`] (NaN otherwise).
    pub waiting_s: f64,
    /// Vehicles whose front is on the lane, when the simulator has [`Sensors::counts`].
    pub vehicles: u32,
    /// Running count of vehicles that crossed the lane's stop line since the start, when the
    /// simulator has [`Sensors::counts`].
    pub crossed: u64,
    /// Seconds since a vehicle was last over the lane's upstream detector (0 while one is on
    /// it; SUMO `inductionloop.getTimeSinceDetection`), when the simulator has
    /// [`Sensors::detectors`] (NaN otherwise).
    pub since_detection_s: f64,
}

/// Readings beyond the halting count of each controlled lane (which every simulator gives),
/// that a simulator may provide only on request: SUMO evaluates each subscribed variable every
/// step, ~0.8 µs per variable and lane, so the backend subscribes only what is asked for, and the
/// native engine leaves out the waiting times and detectors (~7% of its day) unless asked.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Sensors {
    /// [`LaneReading::waiting_s`].
    pub waiting: bool,
    /// [`LaneReading::vehicles`] and [`LaneReading::crossed`].
    pub counts: bool,
    /// [`LaneReading::since_detection_s`] from the upstream detectors.
    pub detectors: bool,
    /// [`Simulator::outgoing_readings`].
    pub outgoing: bool,
}

impl Sensors {
    /// Every reading.
    pub const ALL: Sensors = Sensors {
        waiting: true,
        counts: true,
        detectors: true,
        outgoing: true,
    };

    /// Whether every reading `other` asks for is among these.
    pub fn covers(self, other: Sensors) -> bool {
        (self.waiting || !other.waiting)
            && (self.counts || !other.counts)
            && (self.detectors || !other.detectors)
            && (self.outgoing || !other.outgoing)
    }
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

/// What a simulator reports at the end of a run: emission totals over the vehicles that
/// arrived within the horizon.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunTotals {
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
    /// A promise that the signal state just set stays for the next `steps` steps, so that the
    /// simulator may prepare them ahead (the SUMO backend pipelines its requests). Optional;
    /// the default ignores it.
    fn hold_signal(&mut self, _steps: u32) {}
    /// Advances one 1-s step.
    fn step(&mut self) -> Result<StepStats, SimError>;
    /// Seconds simulated so far (steps executed).
    fn time_s(&self) -> u32;
    /// Per-lane detector readings after the last step, in [`Simulator::lane_ids`] order.
    fn readings(&self) -> &[LaneReading];
    /// Readings of the lanes the junction's links lead to (the scenario's outgoing lanes, in
    /// its order): `vehicles` only, the other fields are 0. Empty without
    /// [`Sensors::outgoing`].
    fn outgoing_readings(&self) -> &[LaneReading];
    /// The readings beyond the basic ones this simulator provides.
    fn sensors(&self) -> Sensors;
    /// Ends the run and returns the emission totals of arrived vehicles (and what else the
    /// simulator could only report at the end).
    fn finish(&mut self) -> Result<RunTotals, SimError>;
}

/// A simulator behind a reference or a box is a simulator.
macro_rules! forward_simulator {
    ($($ptr:ty),*) => {$(
        impl<T: Simulator + ?Sized> Simulator for $ptr {
            fn lane_ids(&self) -> Vec<String> {
                (**self).lane_ids()
            }
            fn set_signal(&mut self, state: &str) -> Result<(), SimError> {
                (**self).set_signal(state)
            }
            fn hold_signal(&mut self, steps: u32) {
                (**self).hold_signal(steps)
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
            fn outgoing_readings(&self) -> &[LaneReading] {
                (**self).outgoing_readings()
            }
            fn sensors(&self) -> Sensors {
                (**self).sensors()
            }
            fn finish(&mut self) -> Result<RunTotals, SimError> {
                (**self).finish()
            }
        }
    )*};
}

forward_simulator!(&mut T, Box<T>);
