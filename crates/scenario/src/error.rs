//! One error type for every way a scenario, a network or a counts file can be wrong.
//! Each message names the file, the line or field, and what was expected.

use std::path::Path;

use thiserror::Error;

/// What is wrong with an input, and where.
#[derive(Debug, Error)]
pub enum ScenarioError {
    /// A file could not be read.
    #[error("{path}: expected {expected}, but it cannot be read")]
    Io {
        /// The file.
        path: String,
        /// What the file should be, e.g. "a scenario TOML file".
        expected: String,
        /// Why it could not be read.
        #[source]
        source: std::io::Error,
    },

    /// An XML input (net, route file, additional file, .sumocfg) or the scenario file's TOML
    /// is malformed or names what does not exist.
    #[error("{path}{}: {message}", line.map(|l| format!(", line {l}")).unwrap_or_default())]
    Net {
        /// The file.
        path: String,
        /// The line of the offending element, when known.
        line: Option<usize>,
        /// What is wrong and what was expected.
        message: String,
    },

    /// A field of the scenario file does not fit the net or the other fields.
    #[error("{path}: field `{field}`: {message}")]
    Scenario {
        /// The scenario file.
        path: String,
        /// The field, e.g. `phases[1].green`.
        field: String,
        /// What is wrong and what was expected.
        message: String,
    },

    /// A row or the header of a counts CSV is wrong.
    #[error("{path}, line {line}{}: {message}", column.as_ref().map(|c| format!(", column `{c}`")).unwrap_or_default())]
    Counts {
        /// The counts file.
        path: String,
        /// The line (1 is the header).
        line: usize,
        /// The column, when one is to blame.
        column: Option<String>,
        /// What is wrong and what was expected.
        message: String,
    },

    /// A command-line option's value does not fit the inputs.
    #[error("{option}: {message}")]
    Option {
        /// The option, e.g. `--day`.
        option: String,
        /// What is wrong and what was expected.
        message: String,
    },
}

/// Reads the text of `path`, a file that should be `expected` (e.g. "a scenario TOML file"):
/// the error names both, with the reason as its source.
pub(crate) fn read_text(path: &Path, expected: impl Into<String>) -> Result<String, ScenarioError> {
    std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
        path: path.display().to_string(),
        expected: expected.into(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use std::error::Error;

    #[test]
    fn an_unreadable_file_names_itself_and_keeps_the_reason_as_its_source() {
        let e =
            super::read_text("/nonexistent/s.toml".as_ref(), "a scenario TOML file").unwrap_err();
        assert_eq!(
            e.to_string(),
            "/nonexistent/s.toml: expected a scenario TOML file, but it cannot be read"
        );
        let source = e.source().expect("the io error");
        let io = source
            .downcast_ref::<std::io::Error>()
            .expect("an io error");
        assert_eq!(io.kind(), std::io::ErrorKind::NotFound);
    }
}
