//! Messages on the TCP stream: one out, one back, and what a failure of the stream means.

use std::io::{self, Read, Write};

use super::{Connection, MAX_MESSAGE_LEN};
use crate::error::{Result, TraciError};

impl Connection {
    /// Runs a transport operation; a failure marks the connection broken.
    pub(super) fn transport(&mut self, op: impl FnOnce(&mut Self) -> Result<()>) -> Result<()> {
        let result = op(self);
        if let Err(e) = &result {
            self.broken = Some(e.with_sources());
        }
        result
    }

    fn io_error(&self, e: io::Error, doing: &str) -> TraciError {
        use io::ErrorKind::*;
        match e.kind() {
            WouldBlock | TimedOut => TraciError::Timeout(self.timeout),
            UnexpectedEof | ConnectionReset | ConnectionAborted | BrokenPipe | NotConnected => {
                TraciError::Closed(format!(
                    "SUMO closed the connection while {doing} ({e}); it has probably exited or \
                     crashed — see its output for the reason"
                ))
            }
            _ => TraciError::Io(e),
        }
    }

    pub(super) fn write_message(&mut self, msg: &[u8]) -> Result<()> {
        self.stream
            .write_all(msg)
            .map_err(|e| self.io_error(e, "the client was sending a command"))
    }

    /// Reads one message body (after its i32 length) into `self.inbuf`.
    pub(super) fn read_message(&mut self) -> Result<()> {
        let mut len = [0u8; 4];
        self.stream
            .read_exact(&mut len)
            .map_err(|e| self.io_error(e, "the client was waiting for a reply"))?;
        let len = i32::from_be_bytes(len);
        let body_len = usize::try_from(len)
            .ok()
            .and_then(|l| l.checked_sub(4))
            .filter(|&l| l <= MAX_MESSAGE_LEN)
            .ok_or_else(|| TraciError::protocol(format!("invalid message length {len}")))?;
        self.inbuf.resize(body_len, 0);
        self.stream
            .read_exact(&mut self.inbuf)
            .map_err(|e| self.io_error(e, "the client was reading a reply"))
    }
}
