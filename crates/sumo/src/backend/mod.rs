//! The SUMO backend: `sumo` driven over TraCI behind the same [`Simulator`] trait as the native
//! engine. The route file comes from the same demand; the signal is set per decision; the steps
//! are pipelined and per-lane readings arrive by subscription with each step's reply; CO2 and
//! fuel come from tripinfo.
//!
//! * `launch`: writing the scenario, starting `sumo`, connecting (with retries on a new port);
//! * `subscribe`: the backend's state and the subscriptions it reads its readings from;
//! * `stepping`: the signal state and the pipelined steps, and the end of the run;
//! * `readings`: the step's statistics and per-lane readings from the subscription results;
//! * `failure`: an error with what SUMO said, after stopping it.

use std::collections::{HashMap, HashSet, VecDeque};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use greentime_scenario::VehicleType;
use greentime_simulator::{LaneReading, RunTotals, Sensors, SimError, Simulator, StepStats};
use greentime_traci::{Connection, InFlight, TraciError};

use crate::core_share::SharedCore;
use crate::locate::SumoError;
use crate::reaper::{SumoChild, TempFolder};

mod failure;
mod launch;
mod readings;
mod stepping;
mod subscribe;

/// The SUMO release the backend is validated against.
pub const SUMO_VERSION: &str = "1.28.0";

/// Where SUMO runs relative to the thread that drives it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum CoreSharing {
    /// SUMO and the driving thread pinned to one CPU (the one fewest other runs of the
    /// process use) and scheduled `SCHED_BATCH`, which makes each reply a hand-over on one
    /// core instead of a cross-core wake-up and lets SUMO work through the pipelined steps
    /// without being preempted (see `core_share.rs`); the thread gets its former CPUs and
    /// policy back when the run ends.
    #[default]
    OneCore,
    /// Both wherever the scheduler puts them.
    Free,
}

/// How to run SUMO.
#[derive(Debug, Clone, Default)]
pub struct SumoOptions {
    /// Path of the `sumo` binary (default: found by [`find_checked_sumo`](crate::find_checked_sumo)).
    pub sumo_bin: Option<PathBuf>,
    /// The run's seed: greentime's arrival times and SUMO's `--seed`.
    pub seed: u64,
    /// Arrivals are generated up to this time, s.
    pub horizon_s: u32,
    /// The vehicle type of the demand's vehicles.
    pub vtype: VehicleType,
    /// Keep SUMO's files (routes, tripinfo, stderr) here instead of a temporary directory.
    pub keep_dir: Option<PathBuf>,
    /// The readings beyond the basic ones to subscribe to (they cost SUMO time every step).
    pub sensors: Sensors,
    /// Where SUMO runs relative to the driving thread (default: on its core).
    pub cores: CoreSharing,
    /// When the run begins, s (SUMO's `--begin`).
    pub begin_s: u32,
    /// How long SUMO may take from its start to accepting the TraCI connection, all attempts
    /// together (default [`DEFAULT_START_TIMEOUT`]).
    pub start_timeout: Option<Duration>,
}

/// How long SUMO may take to load its inputs and accept the TraCI connection.
pub const DEFAULT_START_TIMEOUT: Duration = Duration::from_secs(30);

enum WorkDir {
    Temp(TempFolder),
    Kept(PathBuf),
}

impl WorkDir {
    fn path(&self) -> &Path {
        match self {
            WorkDir::Temp(t) => t.path(),
            WorkDir::Kept(p) => p,
        }
    }
}

/// A running SUMO instance.
pub struct SumoSim {
    child: SumoChild,
    /// Set while SUMO and the driving thread share a CPU.
    core: Option<SharedCore>,
    conn: Option<Connection>,
    dir: WorkDir,
    traffic_light: String,
    controlled: Vec<String>,
    readings: Vec<LaneReading>,
    /// Vehicles on each controlled lane after the last step. Vehicles enter a controlled
    /// (incoming) lane only by insertion and leave it only across its stop line, so the
    /// crossings of a step are: before + inserted − after.
    on_lane: Vec<u32>,
    /// Index of each controlled lane id.
    lane_index: HashMap<String, usize>,
    /// Length of each controlled lane, m (a vehicle's distance to the stop line is this minus
    /// its lane position).
    controlled_length_m: Vec<f64>,
    outgoing: Vec<String>,
    outgoing_readings: Vec<LaneReading>,
    sensors: Sensors,
    /// Index of each outgoing lane id.
    outgoing_index: HashMap<String, usize>,
    /// Controlled-lane index of the vehicles of each route-file flow (the id up to the last '.').
    flow_lane: HashMap<String, usize>,
    /// The ids of the net's lanes, edges, traffic lights and the detectors: sent whatever
    /// their length, since SUMO knows them (see `greentime_traci::MAX_ID_LEN`).
    known: Arc<HashSet<String>>,
    signal: String,
    pending_signal: Option<String>,
    /// Steps the current signal state is known to hold for (see `Simulator::hold_signal`).
    held: u32,
    /// Requests sent whose replies are not read yet, oldest first.
    in_flight: VecDeque<InFlight>,
    steps_in_flight: u32,
    time_s: u32,
}

/// A TraCI failure as a simulator failure: fatal when the connection is gone.
fn traci(e: TraciError) -> SimError {
    if e.is_fatal() {
        SimError::Connection(Box::new(e))
    } else {
        SimError::Command(Box::new(e))
    }
}

impl From<SumoError> for SimError {
    fn from(e: SumoError) -> SimError {
        SimError::Process(Box::new(e))
    }
}

impl SumoSim {
    /// The CPU SUMO and the driving thread share, when they were pinned to one
    /// ([`CoreSharing::OneCore`]).
    pub fn shared_cpu(&self) -> Option<usize> {
        self.core.as_ref().map(SharedCore::cpu)
    }

    /// Process id of the `sumo` child.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }
}

impl Simulator for SumoSim {
    fn set_signal(&mut self, state: &str) -> Result<(), SimError> {
        if state != self.signal {
            self.signal = state.to_string();
            self.pending_signal = Some(state.to_string());
        }
        Ok(())
    }

    fn hold_signal(&mut self, steps: u32) {
        self.held = steps;
    }

    fn step(&mut self) -> Result<StepStats, SimError> {
        self.advance()
    }

    fn time_s(&self) -> u32 {
        self.time_s
    }

    fn readings(&self) -> &[LaneReading] {
        &self.readings
    }

    fn outgoing_readings(&self) -> &[LaneReading] {
        &self.outgoing_readings
    }

    fn sensors(&self) -> Sensors {
        self.sensors
    }

    fn finish(&mut self) -> Result<RunTotals, SimError> {
        self.finish_run()
    }
}

impl Drop for SumoSim {
    fn drop(&mut self) {
        // never leave a sumo process behind, whatever path led here
        self.conn = None;
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
        }
        let _ = self.child.wait();
    }
}
