//! # greentime-scenario
//!
//! The studied system as data: the SUMO network ([`net`]), the scenario file with the signal plan
//! and the movement map ([`scenario`]), and demand built from turning-movement counts ([`demand`]).
//! Everything here is shared by the native engine and the SUMO backend.

pub mod arrivals;
pub mod counts;
pub mod demand;
pub mod error;
pub mod file;
pub mod init;
pub mod junction;
pub mod net;
pub mod plan;
pub mod routes;
pub mod scenario;
pub mod sumocfg;
pub mod support;
pub mod tls;
pub mod vtype;

pub use arrivals::{Arrival, ArrivalStream};
pub use demand::{
    Counts, DAY_S, Day, DayProfile, DaySpec, Demand, DemandInterval, Flow, IntervalCounts,
    MAX_VEHICLES_PER_RUN, check_horizon, check_scale,
};
pub use error::ScenarioError;
pub use file::{MovementFile, PhaseFile, ScenarioFile};
pub use net::{Connection, Edge, Lane, LaneId, Net};
pub use plan::{Phase, ProgramStart, SignalPlan, Stage};
pub use scenario::{DEFAULT_NET_XML, DEFAULT_SCENARIO_TOML, Movement, Scenario};
pub use tls::{TlPhase, TlProgram};
pub use vtype::{ClassDefaults, EmissionClass, VClass, VehicleType};

/// FNV-1a, for short content fingerprints in manifests (not for security).
#[derive(Debug, Clone, Copy)]
pub struct Fnv(u64);

impl Default for Fnv {
    fn default() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv {
    pub fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }
    pub fn finish(&self) -> u64 {
        self.0
    }
}

/// Derives the seed of random stream `stream` of a run from the run's seed (SplitMix64), so that
/// the streams (arrivals, speed factors, dawdling) are independent.
pub fn mix_seed(seed: u64, stream: u64) -> u64 {
    let mut z = seed
        .wrapping_add(stream.wrapping_mul(0x9E37_79B9_7F4A_7C15))
        .wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}
