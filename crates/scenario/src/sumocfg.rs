//! SUMO's own configuration file (`.sumocfg`): the net, route files, additional files and the
//! time span, with paths resolved against the file's folder as SUMO resolves them. Only the
//! option names matter (SUMO ignores the section elements).

use std::path::{Path, PathBuf};

use crate::error::{ScenarioError, read_text};

/// What a `.sumocfg` says about a run.
#[derive(Debug, Clone, PartialEq)]
pub struct SumoConfig {
    /// The file read.
    pub origin: PathBuf,
    /// `net-file`.
    pub net: PathBuf,
    /// `route-files`, in order.
    pub routes: Vec<PathBuf>,
    /// `additional-files`, in order.
    pub additional: Vec<PathBuf>,
    /// `begin`, s (0 when absent).
    pub begin_s: u32,
    /// `end`, s (`None` when absent: SUMO runs until the last vehicle leaves).
    pub end_s: Option<u32>,
    /// Options that change SUMO's traffic and that greentime does not apply (it runs SUMO's
    /// defaults), as `name=value`.
    pub not_applied: Vec<String>,
}

/// Whether a configuration option changes the traffic SUMO simulates (and so cannot be left
/// out without saying so).
fn changes_traffic(name: &str) -> bool {
    name.starts_with("default.")
        || name.starts_with("lanechange.")
        || matches!(
            name,
            "scale"
                | "seed"
                | "random"
                | "time-to-teleport"
                | "lateral-resolution"
                | "max-depart-delay"
                | "eager-insert"
                | "step-method.ballistic"
                | "extrapolate-departpos"
                | "collision.action"
                | "ignore-route-errors"
                | "route-steps"
                | "emergency-insert"
                | "insertion-checks"
                | "random-depart-offset"
                | "device.rerouting.probability"
                | "weights.random-factor"
                | "junction-taz"
        )
}

impl SumoConfig {
    /// Reads a `.sumocfg`.
    pub fn from_file(path: &Path) -> Result<SumoConfig, ScenarioError> {
        let origin = path.display().to_string();
        let text = read_text(path, "a SUMO configuration file (.sumocfg)")?;
        let doc = roxmltree::Document::parse(&text).map_err(|e| ScenarioError::Net {
            path: origin.clone(),
            line: Some(e.pos().row as usize),
            message: format!("not well-formed XML ({e}); expected a SUMO configuration file"),
        })?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let value = |names: &[&str]| -> Option<(String, usize)> {
            doc.descendants()
                .find(|n| names.iter().any(|m| n.has_tag_name(*m)))
                .and_then(|n| {
                    n.attribute("value")
                        .map(|v| (v.to_string(), doc.text_pos_at(n.range().start).row as usize))
                })
        };
        let files = |names: &[&str]| -> Vec<PathBuf> {
            value(names)
                .map(|(v, _)| {
                    v.split(',')
                        .map(str::trim)
                        .filter(|s| !s.is_empty())
                        .map(|f| dir.join(f))
                        .collect()
                })
                .unwrap_or_default()
        };
        let time = |names: &[&str]| -> Result<Option<u32>, ScenarioError> {
            let Some((v, line)) = value(names) else {
                return Ok(None);
            };
            let t: f64 = v.trim().parse().map_err(|_| ScenarioError::Net {
                path: origin.clone(),
                line: Some(line),
                message: format!("<{}> value \"{v}\" is not a time in seconds", names[0]),
            })?;
            if t < 0.0 {
                return Ok(None); // SUMO's -1: no end
            }
            if t.fract() != 0.0 || t > f64::from(u32::MAX) {
                return Err(ScenarioError::Net {
                    path: origin.clone(),
                    line: Some(line),
                    message: format!(
                        "<{}> value {t} is not a whole number of seconds; greentime steps 1 s at a time",
                        names[0]
                    ),
                });
            }
            Ok(Some(t as u32))
        };
        if let Some((v, line)) = value(&["step-length"])
            && v.trim().parse::<f64>().ok() != Some(1.0)
        {
            return Err(ScenarioError::Net {
                path: origin,
                line: Some(line),
                message: format!(
                    "step-length {v}: greentime runs SUMO with 1-s steps (the study's); set step-length to 1"
                ),
            });
        }
        let net = files(&["net-file"])
            .into_iter()
            .next()
            .ok_or_else(|| ScenarioError::Net {
                path: origin.clone(),
                line: None,
                message: "no <net-file value=\"...\"/>; expected the net the configuration runs"
                    .into(),
            })?;
        Ok(SumoConfig {
            origin: path.to_path_buf(),
            net,
            routes: files(&["route-files"]),
            additional: files(&["additional-files"]),
            begin_s: time(&["begin"])?.unwrap_or(0),
            end_s: time(&["end"])?,
            not_applied: doc
                .descendants()
                .filter(|n| n.is_element() && changes_traffic(n.tag_name().name()))
                .filter_map(|n| {
                    n.attribute("value")
                        .map(|v| format!("{}={v}", n.tag_name().name()))
                })
                .collect(),
        })
    }
}
