//! The error type of the crate.

use std::time::Duration;

/// Everything that can go wrong while talking to SUMO.
#[derive(Debug, thiserror::Error)]
pub enum TraciError {
    /// An I/O error that is neither a closed connection nor a timeout (the message says
    /// that much; the error itself is the source).
    #[error("TraCI I/O error")]
    Io(#[from] std::io::Error),
    /// SUMO closed the connection (end of stream, reset, broken pipe) or exited.
    /// Fatal: SUMO has stopped; its own output says why.
    #[error("{0}")]
    Closed(String),
    /// No answer (or no connection) within the configured time.
    #[error("timed out after {0:?} waiting for SUMO")]
    Timeout(Duration),
    /// Bytes that do not follow the TraCI protocol (truncated, bad lengths, unexpected ids).
    #[error("TraCI protocol error: {0}")]
    Protocol(String),
    /// SUMO answered a command with an error (0xFF) or "not implemented" (0x01) status.
    /// The connection stays usable.
    #[error("SUMO answered command 0x{command:02X} with an error: {description}")]
    Command {
        /// The id of the command that failed.
        command: u8,
        /// SUMO's description of the failure.
        description: String,
    },
    /// The client refused to send a command that would misbehave in SUMO (see the traps in
    /// the crate documentation). Nothing was sent.
    #[error("refused by the TraCI client: {0}")]
    Refused(String),
}

/// Result alias with [`TraciError`].
pub type Result<T, E = TraciError> = std::result::Result<T, E>;

impl TraciError {
    /// Builds a [`TraciError::Protocol`].
    pub(crate) fn protocol(msg: impl Into<String>) -> Self {
        TraciError::Protocol(msg.into())
    }

    /// The message followed by its sources' (`TraCI I/O error: broken pipe`).
    pub(crate) fn with_sources(&self) -> String {
        let mut out = self.to_string();
        let mut source = std::error::Error::source(self);
        while let Some(e) = source {
            out.push_str(": ");
            out.push_str(&e.to_string());
            source = e.source();
        }
        out
    }

    /// True for errors after which the connection cannot be used any more
    /// (closed, timed out, I/O failure).
    pub fn is_fatal(&self) -> bool {
        matches!(
            self,
            TraciError::Io(_) | TraciError::Closed(_) | TraciError::Timeout(_)
        )
    }
}
