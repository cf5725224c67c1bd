//! # greentime-engine
//!
//! A native microscopic simulator that reproduces SUMO 1.28's default models for a signalised
//! junction: Krauss car-following with dawdling and the Jacobi (plan-all, then move-all) update,
//! speed factors, internal junction lanes with their own lengths and limits, the red/yellow
//! stopping rules, insertion with a per-lane backlog, halting and waiting bookkeeping, and
//! HBEFA4 emissions, and permissive turns that yield to their foes as SUMO's junction model has
//! them. Vehicles keep their lane (no lane changes), as the scenario prescribes.
//!
//! The engine knows nothing of controllers: it implements [`greentime_simulator::Simulator`].
//!
//! One module per mechanism, in the order of a step:
//!
//! - `engine`: [`Engine`], its construction and the outline of a step;
//! - `lane`, `vehicle`: the data the step works on;
//! - `plan`: the look-ahead, each vehicle's safe speed from the previous state;
//! - `movement`: dawdling, moving, the sensors' bookkeeping and the hand-over to next lanes;
//! - `insertion`: departures into the lane backlogs, and from them into the network;
//! - `readings`: what the controllers read after the step;
//! - `dispatch`: running the step as compiled for the CPU at hand;
//! - `snapshot`: the whole state at one moment, to return to (lookahead control);
//! - with permissive greens that must yield, between plan and move: `approach` (each
//!   vehicle's plan of the links ahead, the approaches it registers), `yielding` (which links
//!   are open to it) and `junction_leaders` (foes inside the junction as leaders), on the
//!   table of [`right_of_way`];
//! - [`krauss`], [`emissions`], [`junction`], [`right_of_way`] (with `crossing`): the models and geometry the
//!   mechanisms use.

#![warn(missing_docs)]

mod approach;
mod crossing;
mod departure;
mod dispatch;
pub mod emissions;
mod engine;
mod foe_conflicts;
mod insertion;
pub mod junction;
mod junction_leaders;
pub mod krauss;
mod lane;
mod lane_change;
mod movement;
mod plan;
mod readings;
pub mod right_of_way;
mod snapshot;
mod vehicle;
mod yielding;

pub use engine::{Departures, Engine, EngineConfig, ExplicitDeparture, VehicleState};
pub use krauss::VehicleType;
pub use snapshot::Snapshot;
