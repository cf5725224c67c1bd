//! # greentime-sumo
//!
//! SUMO, the field's reference simulator, from greentime's side: finding the `sumo` binary
//! ([`locate`]), writing a self-contained SUMO scenario from the same demand the native engine
//! uses ([`export`]), and running `sumo` standalone and reading its outputs ([`standalone`]).
//! Every `sumo` process and temporary folder is tied to greentime's life ([`reaper`]).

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
