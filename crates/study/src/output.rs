//! Writing results: checked before the run, written atomically, with their provenance.
//!
//! * [`OutputDir::prepare`] (a folder) and [`check_file`] (one file) run before any simulation:
//!   the folder is created and a probe written into it, so that a read-only or blocked `--out`
//!   fails at once instead of after hours of runs.
//! * [`write_atomic`] writes a file under a temporary name in its folder and renames it into
//!   place: a reader (or a crash) never sees half a file. [`OutputDir::write_all`] writes every
//!   file of a command that way, only after all of them were written under their temporary
//!   names, and removes the files the command wrote on an earlier run but not on this one (a
//!   reused `--out` keeps no stale `webster-plan.csv` from another controller).
//! * `provenance.json` in the folder records, for each file, what produced it
//!   ([`provenance`]: command, controller, day, scale, seeds, horizon, scenario and counts with
//!   their fingerprints, greentime's version); JSON results also carry it inline, and a
//!   single-file result ([`write_file`]) has it in `<file>.provenance.json`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use serde_json::{Map, Value, json};

use crate::run::Inputs;

/// File name of the per-file provenance record in an output folder.
pub const PROVENANCE_FILE: &str = "provenance.json";

/// What produced a result: `command`, greentime's version, the inputs (scenario and counts
/// with fingerprints, day, scale, horizon) and `extra` (controller, backend, seeds...).
pub fn provenance(command: &str, inputs: Option<&Inputs>, extra: Value) -> Value {
    let mut p = Map::new();
    p.insert("command".into(), json!(command));
    p.insert("greentime_version".into(), json!(env!("CARGO_PKG_VERSION")));
    if let Some(i) = inputs {
        p.insert("scenario".into(), json!(i.scenario.name));
        p.insert("scenario_net".into(), json!(i.scenario.net_origin));
        p.insert(
            "scenario_fingerprint".into(),
            json!(i.scenario.fingerprint()),
        );
        p.insert("counts".into(), json!(i.counts.origin));
        p.insert("counts_fingerprint".into(), json!(i.counts.fingerprint));
        p.insert("day".into(), json!(i.day.to_string()));
        p.insert("scale".into(), json!(i.scale));
        p.insert("horizon_s".into(), json!(i.horizon_s));
    }
    if let Value::Object(extra) = extra {
        p.extend(extra);
    }
    Value::Object(p)
}

fn temp_name(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
}

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = temp_name(path);
    if let Err(e) = std::fs::write(&tmp, bytes) {
        let _ = std::fs::remove_file(&tmp);
        return Err(e).with_context(|| format!("cannot write {}", path.display()));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        anyhow::anyhow!("cannot write {}: {e}", path.display())
    })
}

/// Creates `dir` if needed and proves it writable with a probe file.
fn check_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let probe = dir.join(format!(".greentime-probe-{}", std::process::id()));
    std::fs::write(&probe, b"").with_context(|| format!("cannot write into {}", dir.display()))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// Checks, before the run, that the file `path` can be written: its folder exists or can be
/// created and takes files, and `path` is not a folder.
pub fn check_file(path: &Path) -> Result<()> {
    if path.is_dir() {
        anyhow::bail!(
            "cannot write {}: it is a directory; expected a file name",
            path.display()
        );
    }
    let parent = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    check_dir(parent).with_context(|| format!("cannot write {}", path.display()))
}

/// Writes the single-file result `path` atomically, with its provenance next to it in
/// `<path>.provenance.json`.
pub fn write_file(path: &Path, bytes: &[u8], provenance: &Value) -> Result<()> {
    write_atomic(path, bytes)?;
    let mut side = path.as_os_str().to_owned();
    side.push(".provenance.json");
    let text = serde_json::to_string_pretty(provenance)?;
    write_atomic(Path::new(&side), text.as_bytes())
}

/// An output folder a command owns some file names in.
#[derive(Debug, Clone)]
pub struct OutputDir {
    dir: PathBuf,
    /// Every name the command may write (stale ones are removed).
    owned: Vec<String>,
}

impl OutputDir {
    /// Checks (before the run) that `dir` can take the files `owned`: creates it, writes a
    /// probe, and refuses names that are taken by folders.
    pub fn prepare(dir: &Path, owned: &[&str]) -> Result<OutputDir> {
        if dir.exists() && !dir.is_dir() {
            anyhow::bail!(
                "--out {}: it is a file; expected a directory (created if missing)",
                dir.display()
            );
        }
        check_dir(dir)?;
        for name in owned.iter().chain(&[PROVENANCE_FILE]) {
            let p = dir.join(name);
            if p.is_dir() {
                anyhow::bail!(
                    "cannot write {}: a directory of that name is in the way",
                    p.display()
                );
            }
        }
        Ok(OutputDir {
            dir: dir.to_path_buf(),
            owned: owned.iter().map(|s| s.to_string()).collect(),
        })
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// Writes `files` (name, contents), every one under a temporary name first, then renames
    /// them into place; removes the owned files not among them; records `provenance` for each
    /// in `provenance.json` (kept for files other commands wrote there).
    pub fn write_all(&self, files: &[(&str, Vec<u8>)], provenance: &Value) -> Result<()> {
        let mut staged = Vec::new();
        for (name, bytes) in files {
            debug_assert!(self.owned.iter().any(|o| o == name), "{name} not owned");
            let path = self.dir.join(name);
            let tmp = temp_name(&path);
            if let Err(e) = std::fs::write(&tmp, bytes) {
                let _ = std::fs::remove_file(&tmp);
                for (t, _) in &staged {
                    let _ = std::fs::remove_file(t);
                }
                return Err(e).with_context(|| format!("cannot write {}", path.display()));
            }
            staged.push((tmp, path));
        }
        for (tmp, path) in &staged {
            std::fs::rename(tmp, path)
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
        let written: Vec<&str> = files.iter().map(|(n, _)| *n).collect();
        for stale in self.owned.iter().filter(|o| !written.contains(&o.as_str())) {
            let p = self.dir.join(stale);
            if p.is_file() {
                std::fs::remove_file(&p).with_context(|| {
                    format!("cannot remove {}, left from an earlier run", p.display())
                })?;
            }
        }
        // the record: others' entries kept, this command's replaced
        let record_path = self.dir.join(PROVENANCE_FILE);
        let mut record: Map<String, Value> = std::fs::read_to_string(&record_path)
            .ok()
            .and_then(|t| serde_json::from_str::<Value>(&t).ok())
            .and_then(|v| v.get("files").and_then(Value::as_object).cloned())
            .unwrap_or_default();
        for o in &self.owned {
            record.remove(o);
        }
        for name in written {
            record.insert(name.to_string(), provenance.clone());
        }
        let text = serde_json::to_string_pretty(&json!({ "files": record }))?;
        write_atomic(&record_path, text.as_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn files_are_replaced_whole_and_stale_ones_removed() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("out");
        let out = OutputDir::prepare(&dir, &["a.csv", "b.csv"]).unwrap();
        std::fs::write(dir.join("mine.txt"), "user's").unwrap();
        let p1 = json!({"command": "one"});
        out.write_all(&[("a.csv", b"1".to_vec()), ("b.csv", b"2".to_vec())], &p1)
            .unwrap();
        out.write_all(&[("a.csv", b"3".to_vec())], &json!({"command": "two"}))
            .unwrap();
        assert_eq!(std::fs::read_to_string(dir.join("a.csv")).unwrap(), "3");
        assert!(!dir.join("b.csv").exists(), "stale b.csv removed");
        assert_eq!(
            std::fs::read_to_string(dir.join("mine.txt")).unwrap(),
            "user's"
        );
        let record: Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join(PROVENANCE_FILE)).unwrap())
                .unwrap();
        assert_eq!(record["files"]["a.csv"]["command"], "two");
        assert!(record["files"].get("b.csv").is_none());
        // another command's files keep their entries
        let other = OutputDir::prepare(&dir, &["c.json"]).unwrap();
        other
            .write_all(&[("c.json", b"{}".to_vec())], &json!({"command": "three"}))
            .unwrap();
        let record: Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join(PROVENANCE_FILE)).unwrap())
                .unwrap();
        assert_eq!(record["files"]["a.csv"]["command"], "two");
        assert_eq!(record["files"]["c.json"]["command"], "three");
        // no temporary file left behind
        let names: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert!(names.iter().all(|n| !n.starts_with('.')), "{names:?}");
    }

    #[test]
    fn a_blocked_name_fails_before_anything_is_written() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("out");
        std::fs::create_dir_all(dir.join("b.csv")).unwrap();
        let e = OutputDir::prepare(&dir, &["a.csv", "b.csv"]).unwrap_err();
        assert!(e.to_string().contains("b.csv"), "{e}");
        let file = tmp.path().join("f");
        std::fs::write(&file, "").unwrap();
        let e = OutputDir::prepare(&file, &["a.csv"]).unwrap_err();
        assert!(e.to_string().contains("it is a file"), "{e}");
        let e = check_file(&dir).unwrap_err();
        assert!(e.to_string().contains("it is a directory"), "{e}");
    }
}
