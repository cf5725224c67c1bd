//! The scenario file (TOML) as written on disk; `docs/scenario.md` documents every key.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::plan::{Stage, defaults};

/// A scenario file: which net, which traffic light, the signal plan and the movements.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// A name for reports.
    pub name: String,
    /// Path of the `.net.xml`, relative to the scenario file.
    pub net: String,
    /// Id of the traffic light the controllers drive.
    pub traffic_light: String,
    /// Yellow after each green, s, for phases that do not say.
    #[serde(default = "yellow_s")]
    pub yellow_s: u32,
    /// All-red after each yellow, s, for phases that do not say.
    #[serde(default = "all_red_s")]
    pub all_red_s: u32,
    /// Shortest green, s, for phases that do not say.
    #[serde(default = "min_green_s")]
    pub min_green_s: u32,
    /// Longest green, s, for phases that do not say.
    #[serde(default = "max_green_s")]
    pub max_green_s: u32,
    /// The fixed-time controller's green, s (and the program green of phases that do not say).
    #[serde(default = "fixed_green_s")]
    pub fixed_green_s: u32,
    /// The program's time shift, s (SUMO's `offset`).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub offset_s: i64,
    /// Distance of the upstream detectors from the stop line, in seconds of travel at the
    /// lane's speed limit (SUMO's actuated `detector-gap`).
    #[serde(default = "detector_gap_s")]
    pub detector_gap_s: f64,
    /// The green phases in cycle order.
    pub phases: Vec<PhaseFile>,
    /// Turning movements by name (the counts file's columns); derived from the net when absent.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub movements: BTreeMap<String, MovementFile>,
}

/// One green phase.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhaseFile {
    /// A name for tables and messages.
    pub name: String,
    /// The green state, one SUMO signal letter (`G g y r u s o O`) per link index.
    pub green: String,
    /// The yellow state; default: the green with every `G`/`g` turned into `y`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub yellow: Option<String>,
    /// This phase's yellow, s (default: the file's `yellow_s`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub yellow_s: Option<u32>,
    /// This phase's all-red, s (default: the file's `all_red_s`); its state is the yellow with
    /// every `y` turned into `r`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub all_red_s: Option<u32>,
    /// The whole transition after the green, state by state (instead of `yellow`, `yellow_s`
    /// and `all_red_s`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub transitions: Option<Vec<Stage>>,
    /// Shortest green, s (default: the file's `min_green_s`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_green_s: Option<u32>,
    /// Longest green, s (default: the file's `max_green_s`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_green_s: Option<u32>,
    /// The program's green, s (default: the file's `fixed_green_s`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub green_s: Option<u32>,
}

/// A turning movement: from one edge to another on some of the from-edge's lanes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MovementFile {
    /// The incoming edge.
    pub from: String,
    /// The outgoing edge.
    pub to: String,
    /// Lane indices of `from` the movement uses (0 = rightmost); its count is split evenly.
    pub lanes: Vec<usize>,
}

fn yellow_s() -> u32 {
    defaults::YELLOW_S
}
fn all_red_s() -> u32 {
    defaults::ALL_RED_S
}
fn min_green_s() -> u32 {
    defaults::MIN_GREEN_S
}
fn max_green_s() -> u32 {
    defaults::MAX_GREEN_S
}
fn fixed_green_s() -> u32 {
    defaults::FIXED_GREEN_S
}
fn detector_gap_s() -> f64 {
    defaults::DETECTOR_GAP_S
}
fn is_zero(x: &i64) -> bool {
    *x == 0
}
