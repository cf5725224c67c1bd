//! One error type for every way a scenario, a network or a counts file can be wrong.
//! Each message names the file, the line or field, and what was expected.

use std::path::Path;

use thiserror::Error;

#[derive(Debug, Error)]
pub enum ScenarioError {
    #[error("{path}: expected {expected}, but it cannot be read")]
    Io {
        path: String,
        expected: String,
        #[source]
        source: std::io::Error,
    },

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
