//! # greentime-simulator
//!
//! The one interface between controllers and simulators: [`Simulator`] (set the signal state,
//! advance one second, read per-lane detectors), implemented by the native engine and the SUMO
//! backend alike, and [`MetricsRecorder`], the single implementation of the study's metrics that
//! both backends feed.

#![warn(missing_docs)]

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
    /// Moving vehicles (speed ≥ 0.1 m/s, the complement of [`LaneReading::halting`]) whose front
    /// is on the lane, by the distance of their front to the stop line in the bins of
    /// [`APPROACH_BIN_EDGES_M`], when the simulator has [`Sensors::approach`] (0 otherwise).
    pub approach_moving: [u32; APPROACH_BINS],
}

/// Upper edges of the distance bins of [`LaneReading::approach_moving`], m from the stop line:
/// 0–30, 30–60, 60–120 and beyond 120 m.
pub const APPROACH_BIN_EDGES_M: [f64; APPROACH_BINS - 1] = [30.0, 60.0, 120.0];

/// Number of distance bins of [`LaneReading::approach_moving`].
pub const APPROACH_BINS: usize = 4;

/// Speed below which a vehicle counts as halting, m/s (SUMO's `SUMO_const_haltingSpeed`).
pub const HALTING_SPEED_MPS: f64 = 0.1;

/// The bin of [`LaneReading::approach_moving`] of a vehicle whose front is `distance_m` from
/// the stop line (each bin holds its lower edge).
#[inline]
pub fn approach_bin(distance_m: f64) -> usize {
    APPROACH_BIN_EDGES_M
        .iter()
        .position(|&edge| distance_m < edge)
        .unwrap_or(APPROACH_BINS - 1)
}

impl LaneReading {
    /// Readings of lanes with these halting counts and nothing else (the other readings at
    /// their defaults): all that queue-based controllers and the metrics read.
    pub fn of_halting(halting: &[u32]) -> Vec<LaneReading> {
        halting
            .iter()
            .map(|&h| LaneReading {
                halting: h,
                ..LaneReading::default()
            })
            .collect()
    }
}

/// Readings beyond the halting count of each controlled lane (which every simulator gives),
/// that a simulator may provide only on request: SUMO evaluates each subscribed variable of each
/// lane every step, so the backend subscribes only what is asked for, and the native engine
/// leaves out the waiting times and detectors unless asked (their costs are in `docs/engine.md`,
/// "Speed").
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
    /// [`LaneReading::approach_moving`]: where the moving vehicles are on each lane (the SUMO
    /// backend reads every vehicle's lane, position and speed for it).
    pub approach: bool,
}

impl Sensors {
    /// Every reading.
    pub const ALL: Sensors = Sensors {
        waiting: true,
        counts: true,
        detectors: true,
        outgoing: true,
        approach: true,
    };

    /// Whether every reading `other` asks for is among these.
    pub fn covers(self, other: Sensors) -> bool {
        (self.waiting || !other.waiting)
            && (self.counts || !other.counts)
            && (self.detectors || !other.detectors)
            && (self.outgoing || !other.outgoing)
            && (self.approach || !other.approach)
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
    /// Vehicles that reached the end of their route.
    pub arrived: u64,
    /// Their CO2 emissions, mg.
    pub co2_mg: f64,
    /// Their fuel consumption, mg.
    pub fuel_mg: f64,
}

/// An error a simulator's own failure is wrapped in (a TraCI or SUMO error).
pub type BoxedError = Box<dyn std::error::Error + Send + Sync>;

/// A simulator failure: the message says what happened and, where it can, how to fix it.
///
/// Each message is said once along the error's chain (`a: b: c`, as the command line prints
/// it): a variant that wraps an error either shows it through [`std::error::Error::source`] or
/// includes its text, never both.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The inputs or the calls cannot be simulated as given: a bad argument (a signal state
    /// of the wrong length, a green that is not finite), a call out of order (a step before a
    /// reset or after the end), or a simulator started without what the caller needs.
    #[error("{0}")]
    Invalid(String),
    /// The connection to the simulator failed (it closed the connection, exited, or did not
    /// answer in time): the simulator is gone. Wraps the client's error.
    #[error(transparent)]
    Connection(BoxedError),
    /// The simulator refused one request (a TraCI command answered with an error, or one the
    /// client refused to send); the connection itself still works. Wraps the client's error.
    #[error(transparent)]
    Command(BoxedError),
    /// The simulator's program or files: not found or of the wrong release, not started, an
    /// input not written or an output not read. Wraps that error.
    #[error(transparent)]
    Process(BoxedError),
    /// A run that the simulator ended: `message` says when, what failed (the text of `cause`,
    /// which is why `cause` is not also its source) and what the simulator said before it
    /// stopped.
    #[error("{message}")]
    Stopped {
        /// The whole story, as users see it.
        message: String,
        /// The failure that ended the run, when there was one (not only a bad exit).
        cause: Option<Box<SimError>>,
    },
}

/// An error's message followed by its sources' (`a: b: c`), as the command line prints an
/// error chain.
pub fn with_sources(e: &dyn std::error::Error) -> String {
    let mut out = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        out.push_str(": ");
        out.push_str(&s.to_string());
        source = s.source();
    }
    out
}

/// A traffic simulation with one signalised junction, stepped one second at a time.
pub trait Simulator {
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
    /// Per-lane detector readings after the last step, one per controlled lane in the
    /// scenario's order (`Scenario::controlled_lane_ids`).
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
