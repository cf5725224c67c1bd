//! # greentime-scenario
//!
//! Everything a run reads, as data both simulators (the native engine and the SUMO backend)
//! take unchanged:
//!
//! - the **scenario** ([`scenario`], written as [`file`](mod@file)): which net, which traffic light, its
//!   signal plan and the turning movements, validated against the net, with warnings for what
//!   is legal but probably not meant; the study's own intersection is embedded
//!   ([`Scenario::default_scenario`]);
//! - **demand from counts**: turning-movement counts per day and interval ([`counts`]), the
//!   piecewise-constant Poisson demand built from them ([`demand`]) and its seeded arrivals
//!   ([`arrivals`]);
//! - **SUMO networks** ([`net`]): lanes, edges, connections, and the junctions' right-of-way
//!   tables ([`junction`]);
//! - **signal programs**: a net's or additional file's `<tlLogic>` ([`tls`]) turned into the
//!   green phases and transitions the controllers work with ([`plan`]); [`init`] writes a
//!   scenario file from a net's own program (`scenario init`);
//! - **route files** ([`routes`]): `<vType>`s and their distributions, routes, vehicles, trips
//!   and flows with SUMO's semantics, drawn into one run's vehicles; vehicle classes and types
//!   in [`vtype`];
//! - **SUMO configurations** ([`sumocfg`]): a `.sumocfg`'s net, route and additional files and
//!   time span;
//! - **refusals** ([`support`]): what the native engine does not model is refused before a run,
//!   naming the feature, the element and the fix.
//!
//! Every error ([`ScenarioError`]) names the file, the line or field, and what was expected.

#![warn(missing_docs)]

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
mod xml;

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
    /// Adds `bytes` to the hash.
    pub fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }
    /// The hash of everything written so far.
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
