//! One error type for every way a scenario, a network or a counts file can be wrong.
//! Each message names the file, the line or field, and what was expected.

use thiserror::Error;

#[derive(Debug, Error)]
pub enum ScenarioError {
    #[error("{path}: {message}")]
    Io { path: String, message: String },

    #[error("{path}{}: {message}", line.map(|l| format!(", line {l}")).unwrap_or_default())]
    Net {
        path: String,
        line: Option<usize>,
        message: String,
    },

    #[error("{path}: field `{field}`: {message}")]
    Scenario {
        path: String,
        field: String,
        message: String,
    },

    #[error("{path}, line {line}{}: {message}", column.as_ref().map(|c| format!(", column `{c}`")).unwrap_or_default())]
    Counts {
        path: String,
        line: usize,
        column: Option<String>,
        message: String,
    },

    #[error("{option}: {message}")]
    Option { option: String, message: String },
}
