//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong in this crate.
///
/// File errors always name the file and say what is wrong with it.
#[derive(Debug, thiserror::Error)]
pub enum RlError {
    /// A tensor operation failed (a bug, or an impossible shape).
    #[error("tensor operation failed: {0}")]
    Candle(#[from] candle_core::Error),
    /// A configuration value is out of range or inconsistent.
    #[error("invalid PPO configuration: {0}")]
    Config(String),
    /// The environment broke its contract (e.g. returned an observation of the wrong size).
    #[error("environment error: {0}")]
    Env(String),
    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A checkpoint file does not exist.
    #[error("{}: file is missing ({what})", path.display())]
    Missing {
        /// The file that should exist.
        path: PathBuf,
        /// What the file holds.
        what: &'static str,
    },
    /// A safetensors file is truncated, corrupted or does not hold the expected tensors.
    #[error("{}: corrupted or truncated tensor file: {reason}", path.display())]
    Weights {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A checkpoint manifest cannot be parsed or is inconsistent.
    #[error("{}: invalid checkpoint manifest: {reason}", path.display())]
    Manifest {
        /// The manifest file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A saved policy was trained on observations of another size than the caller's.
    #[error(
        "{}: the policy takes observations of size {found}, but {expected} was expected \
         (was it trained on another environment/observation layout?)",
        path.display()
    )]
    ObsDimMismatch {
        /// The manifest file of the policy.
        path: PathBuf,
        /// The size the caller expects.
        expected: usize,
        /// The size the policy was trained with.
        found: usize,
    },
}

/// This crate's result type.
pub type Result<T> = std::result::Result<T, RlError>;
