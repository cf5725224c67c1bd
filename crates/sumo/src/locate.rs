//! Finding the `sumo` binary: `--sumo-bin`, `$SUMO_HOME/bin`, the `eclipse-sumo` Python
//! package, or `PATH`.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::reaper::{die_with_parent, sumo_command};

/// Errors from locating or running SUMO.
#[derive(Debug, thiserror::Error)]
pub enum SumoError {
    /// No runnable `sumo` of the validated release; the message says where it looked and how
    /// to install one.
    #[error("{0}")]
    NotFound(String),
    /// A file or process operation failed: `context` names the file or process and what was
    /// being done, `source` says why.
    #[error("{context}")]
    Io {
        /// The path or process, and the operation (`net.net.xml: cannot write`).
        context: String,
        /// Why it failed.
        source: std::io::Error,
    },
    /// `sumo` ran and exited with an error; the message holds what it printed.
    #[error("sumo failed: {0}")]
    Failed(String),
    /// An output file of `sumo` that greentime cannot read.
    #[error("{path}: {message}")]
    Output {
        /// The file.
        path: String,
        /// What is wrong with it.
        message: String,
    },
}

impl SumoError {
    /// A [`SumoError::Io`] about `context` (a path, a process, an operation).
    pub fn io(context: impl Into<String>, source: std::io::Error) -> SumoError {
        SumoError::Io {
            context: context.into(),
            source,
        }
    }
}

/// How to get SUMO, for error messages.
pub const INSTALL_HINT: &str = "install SUMO 1.28 with `pip install eclipse-sumo==1.28.0` (the project's `scripts/setup.sh` does this), or pass --sumo-bin /path/to/sumo, or set SUMO_HOME";

fn runs(bin: &Path) -> bool {
    sumo_command(bin)
        .arg("--version")
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false)
}

/// Finds a runnable `sumo`. `explicit` (from `--sumo-bin`) wins and must work.
pub fn find_sumo(explicit: Option<&Path>) -> Result<PathBuf, SumoError> {
    if let Some(p) = explicit {
        if runs(p) {
            return Ok(p.to_path_buf());
        }
        return Err(SumoError::NotFound(format!(
            "--sumo-bin {}: not a runnable sumo binary ({}); {INSTALL_HINT}",
            p.display(),
            if p.exists() {
                "it does not run `--version`"
            } else {
                "no such file"
            }
        )));
    }
    let mut candidates = Vec::new();
    let home = std::env::var_os("SUMO_HOME").filter(|h| !h.is_empty());
    if let Some(home) = &home {
        let home = Path::new(home);
        if !home.is_dir() {
            return Err(SumoError::NotFound(format!(
                "SUMO_HOME is {}, which is not a directory; point it at a SUMO {} installation (the folder holding bin/sumo) or unset it",
                home.display(),
                crate::SUMO_VERSION
            )));
        }
        let bin = home.join("bin").join("sumo");
        if bin.is_file() && runs(&bin) {
            return Ok(bin);
        }
        warn_once(&format!(
            "SUMO_HOME is {} but {} is not a runnable sumo; looking in the eclipse-sumo Python package and on PATH instead",
            home.display(),
            bin.display()
        ));
    }
    // the eclipse-sumo package's real binary before PATH, whose `sumo` may be a Python wrapper
    let mut python = Command::new("python3");
    die_with_parent(&mut python);
    if let Ok(out) = python
        .args(["-c", "import sumo; print(sumo.SUMO_HOME)"])
        .output()
        && out.status.success()
    {
        let home = String::from_utf8_lossy(&out.stdout).trim().to_string();
        candidates.push(Path::new(&home).join("bin").join("sumo"));
    }
    if let Ok(path) = std::env::var("PATH") {
        for dir in std::env::split_paths(&path) {
            candidates.push(dir.join("sumo"));
        }
    }
    candidates
        .into_iter()
        .find(|c| c.is_file() && runs(c))
        .ok_or_else(|| SumoError::NotFound(format!("no sumo binary found on SUMO_HOME, PATH or in the eclipse-sumo Python package; {INSTALL_HINT}")))
}

/// Finds a runnable `sumo` ([`find_sumo`]) and checks that it is the SUMO release greentime
/// is validated against ([`crate::SUMO_VERSION`]).
pub fn find_checked_sumo(explicit: Option<&Path>) -> Result<PathBuf, SumoError> {
    let bin = find_sumo(explicit)?;
    let version = sumo_version(&bin)?;
    if !version.contains(crate::SUMO_VERSION) {
        return Err(SumoError::NotFound(format!(
            "{} is `{version}`; greentime's SUMO backend needs SUMO {v} (pip install eclipse-sumo=={v})",
            bin.display(),
            v = crate::SUMO_VERSION
        )));
    }
    Ok(bin)
}

/// A warning on stderr, once per process (finding SUMO happens once per run).
fn warn_once(message: &str) {
    use std::io::Write as _;
    static WARNED: std::sync::Once = std::sync::Once::new();
    WARNED.call_once(|| {
        let _ = writeln!(std::io::stderr(), "warning: {message}");
    });
}

/// The version line `sumo --version` prints, e.g. `Eclipse SUMO sumo 1.28.0`.
pub fn sumo_version(bin: &Path) -> Result<String, SumoError> {
    let out = sumo_command(bin)
        .arg("--version")
        .output()
        .map_err(|e| SumoError::io(bin.display().to_string(), e))?;
    Ok(String::from_utf8_lossy(&out.stdout)
        .lines()
        .next()
        .unwrap_or("")
        .to_string())
}
