//! Big-endian encoding of TraCI values, commands, statuses and messages.
//!
//! * A **message** is `i32 total_len` (counting its own 4 bytes) followed by commands.
//! * A **command** is `u8 len, u8 id, body` with `len = 2 + |body| <= 255` (short form) or
//!   `0x00, i32 len, u8 id, body` with `len = 6 + |body|` (long form).
//! * A **typed value** is a one-byte type tag followed by the value.
//!
//! The [`Reader`] never panics: every read is bounds-checked and truncated or malformed input
//! gives [`TraciError::Protocol`](crate::TraciError::Protocol).

mod reader;
mod status;
mod value;
mod writer;

pub use reader::{MAX_COMPOUND_DEPTH, Reader};
pub use status::Status;
pub use value::Value;
pub use writer::{Writer, frame_message};
