//! # greentime-engine
//!
//! A native microscopic simulator that reproduces SUMO 1.28's default models for a signalised
//! junction: Krauss car-following with dawdling and the Jacobi (plan-all, then move-all) update,
//! speed factors, internal junction lanes with their own lengths and limits, the red/yellow
//! stopping rules, insertion with a per-lane backlog, halting and waiting bookkeeping, and
//! HBEFA4 emissions. Vehicles keep their lane (no lane changes), as the scenario prescribes.
//!
//! The engine knows nothing of controllers: it implements [`greentime_simulator::Simulator`].

pub mod emissions;
mod engine;
pub mod junction;
pub mod krauss;

pub use engine::{Departures, Engine, EngineConfig, ExplicitDeparture, VehicleState};
pub use krauss::VehicleType;
