//! # greentime-sumo
//!
//! SUMO, the field's reference simulator, from greentime's side:
//!
//! * [`backend`]: [`SumoSim`], `sumo` driven over TraCI (the `greentime-traci` client) behind
//!   the same [`Simulator`](greentime_simulator::Simulator) trait as the native engine. Its
//!   vehicles are the study's arrival times for the run's seed ([`SumoSim::launch`]) or one
//!   run's vehicles of route files ([`SumoSim::launch_vehicles`]); the signal is set per
//!   decision, the steps are pipelined, the readings come by subscription, CO2 and fuel from
//!   tripinfo. SUMO and its driving thread may share one CPU ([`CoreSharing`]).
//! * [`export`]: a self-contained SUMO scenario (net, routes, signal program, detectors,
//!   `.sumocfg`) from the same inputs the native engine uses, with every id XML-escaped.
//! * [`standalone`]: running `sumo` on an exported scenario and reading its outputs (FCD,
//!   tripinfo emissions, summary).
//! * [`locate`]: finding a runnable `sumo` of the validated release ([`SUMO_VERSION`]):
//!   `--sumo-bin`, `$SUMO_HOME`, the `eclipse-sumo` Python package, `PATH`.
//! * [`reaper`]: every `sumo` process and temporary folder is tied to greentime's life, and
//!   every `sumo` runs with the same quiet options ([`reaper::QUIET_ARGS`]).

#![warn(missing_docs)]

pub mod backend;
mod core_share;
pub mod export;
pub mod locate;
pub mod reaper;
pub mod standalone;

pub use backend::{CoreSharing, DEFAULT_START_TIMEOUT, SUMO_VERSION, SumoOptions, SumoSim};
pub use export::{
    ExportedScenario, RouteVehicle, Routes, SignalProgram, export_scenario, export_scenario_span,
    realisation_xml, xml_escape,
};
pub use locate::{SumoError, find_checked_sumo, find_sumo};
pub use standalone::{read_fcd, read_tripinfo_emissions};
