//! # greentime-control
//!
//! The study's control loop and its controllers. The loop is written once over
//! [`greentime_simulator::Simulator`], so every controller runs unchanged on every backend:
//! at each green start the controller picks that green's duration, the simulator runs the green,
//! then the yellow, then the next phase of the fixed cycle.

#![warn(missing_docs)]

mod controllers;
mod decision_loop;
pub mod extend_mdp;
mod gap;
pub mod mdp;
mod pressure;
pub mod webster;

pub use controllers::{Actuated, Controller, Decision, FixedTime, Program};
pub use decision_loop::{DayRun, DecisionLoop, GreenRecord, GreenRun, Interval, run_day};
pub use gap::GapActuated;
pub use pressure::MaxPressure;
pub use webster::Webster;
