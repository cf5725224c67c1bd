//! A small pure-Rust [TraCI](https://sumo.dlr.de/docs/TraCI.html) client for SUMO 1.28
//! (API version 22), used by greentime's SUMO backend to drive traffic signals.
//!
//! * [`codec`]: big-endian values, commands (short and long form), statuses and messages.
//! * [`Connection`]: a TCP connection with typed helpers, variable subscriptions and
//!   [`Batch`]es (several commands in one message, the simulation step last).
//! * [`connect_with_retry`] / [`free_port`]: connecting to a freshly launched `sumo`.
//!
//! Client-side guards for traps of SUMO 1.28's TraCI server:
//! 1. ids and string parameters over [`MAX_ID_LEN`] bytes are refused: SUMO aborts when an
//!    error description exceeds 248 bytes; traffic-light states are checked for their letters
//!    and (via [`Connection::set_red_yellow_green_state`]) their length, as SUMO aborts on a
//!    length mismatch too;
//! 2. a simulation step to a time that is not in the future is refused;
//! 3. a batch always sends its step last;
//! 4. a batch whose step spans several simulation steps is sent as two messages (SUMO 1.28
//!    drops the other replies of such a message).
//!
//! ```no_run
//! use greentime_traci::{connect_with_retry, constants::*, free_port};
//! use std::time::Duration;
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let port = free_port()?;
//! let mut child = std::process::Command::new("sumo")
//!     .args(["-n", "net.xml", "--remote-port", &port.to_string(), "--num-clients", "1"])
//!     .spawn()?;
//! let mut conn = connect_with_retry(port, &mut child, Duration::from_secs(30))?;
//! conn.subscribe(CMD_SUBSCRIBE_LANE_VARIABLE, "W2C_0", &[LAST_STEP_VEHICLE_HALTING_NUMBER],
//!     INVALID_DOUBLE_VALUE, INVALID_DOUBLE_VALUE)?;
//! for _ in 0..10 {
//!     conn.simulation_step(0.0)?;
//!     let halting = conn.subscription(CMD_SUBSCRIBE_LANE_VARIABLE, "W2C_0")
//!         .and_then(|s| s.i32(LAST_STEP_VEHICLE_HALTING_NUMBER));
//!     println!("{halting:?}");
//! }
//! conn.close()?;
//! child.wait()?;
//! # Ok(()) }
//! ```

#![warn(missing_docs)]

pub mod batch;
pub mod codec;
pub mod connection;
pub mod constants;
pub mod error;
pub mod subscription;

pub use batch::{Batch, MAX_ID_LEN, Reply};
pub use codec::{Reader, Status, Value, Writer};
pub use connection::{Connection, DEFAULT_TIMEOUT, InFlight, connect_with_retry, free_port};
pub use error::{Result, TraciError};
pub use subscription::SubscriptionResult;
