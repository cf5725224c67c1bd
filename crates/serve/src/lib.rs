//! # greentime-serve
//!
//! The controller at an IoT-enabled intersection: `serve` takes detector readings and decision
//! requests over MQTT and answers with signal commands from the same [`greentime_control`]
//! controllers as the offline runs, inside a safety envelope of its own (greens within bounds,
//! fallback to gap-actuated and fixed-time control on bad readings); an HTTP API shows its state
//! and metrics. The field rig ([`field`]) is the other end: a simulated intersection that
//! publishes its readings, with injected faults, and applies the commands. The message schema
//! and the rules are in `docs/serve.md`.

#![warn(missing_docs)]

pub mod bench;
pub mod envelope;
pub mod faults;
pub mod field;
pub mod http;
mod intersection;
pub mod mqtt;
pub mod reject;
pub mod runtime;
pub mod schema;
pub mod server;

pub use envelope::EnvelopeConfig;
pub use intersection::{Handled, Intersection, Stats};
