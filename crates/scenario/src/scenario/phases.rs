//! The phases of a scenario file, checked against the traffic light: each state one signal
//! letter per link, green bounds that hold the program green, and the transition (yellow,
//! all-red, or the listed stages) after each green.

use super::{FieldErr, Link};
use crate::error::ScenarioError;
use crate::file::{PhaseFile, ScenarioFile};
use crate::net::LaneId;
use crate::plan::{Phase, Stage};

/// The plan's phases; `n_links` is the number of links the traffic light controls, `links`
/// its links in link-index order.
pub(super) fn phases(
    file: &ScenarioFile,
    n_links: usize,
    links: &[Link],
    controlled_lanes: &[LaneId],
    outgoing_lanes: &[LaneId],
    field_err: FieldErr<'_>,
) -> Result<Vec<Phase>, ScenarioError> {
    let check_state = |field: String, state: &str| -> Result<(), ScenarioError> {
        if state.chars().count() != n_links {
            return Err(field_err(
                &field,
                format!(
                    "state \"{state}\" has {} characters but traffic light `{}` controls {n_links} links; expected one signal letter (G g y r ...) per link",
                    state.chars().count(),
                    file.traffic_light
                ),
            ));
        }
        if let Some(c) = state.chars().find(|c| !"GgyrusoO".contains(*c)) {
            return Err(field_err(
                &field,
                format!(
                    "state \"{state}\" holds `{c}`; expected SUMO's signal letters G, g, y, r (or u, s, o, O)"
                ),
            ));
        }
        Ok(())
    };
    let mut phases = Vec::new();
    for (i, p) in file.phases.iter().enumerate() {
        let field = |key: &str| format!("phases[{i}].{key}");
        check_state(field("green"), &p.green)?;
        let transition = transition_of(file, p).map_err(|(key, m)| field_err(&field(key), m))?;
        for (k, stage) in transition.iter().enumerate() {
            check_state(field(&format!("transitions[{k}].state")), &stage.state)?;
        }
        let min_green_s = p.min_green_s.unwrap_or(file.min_green_s);
        let max_green_s = p.max_green_s.unwrap_or(file.max_green_s);
        if min_green_s == 0 {
            return Err(field_err(
                &field("min_green_s"),
                "must be at least 1 s".into(),
            ));
        }
        if min_green_s > max_green_s {
            return Err(field_err(
                &field("min_green_s"),
                format!(
                    "{min_green_s} s exceeds the phase's max_green_s = {max_green_s} s; expected min_green_s <= max_green_s"
                ),
            ));
        }
        let program_green_s = p.green_s.unwrap_or(file.fixed_green_s);
        if !(min_green_s..=max_green_s).contains(&program_green_s) {
            return Err(field_err(
                &field("green_s"),
                format!(
                    "the program green {program_green_s} s lies outside the phase's bounds [{min_green_s}, {max_green_s}] s; widen min_green_s/max_green_s or change green_s"
                ),
            ));
        }
        let mut served_lanes = Vec::new();
        let mut downstream_lanes = Vec::new();
        for &(ix, from, to) in links {
            if matches!(p.green.as_bytes()[ix], b'G' | b'g') {
                let pos = controlled_lanes.iter().position(|&l| l == from).unwrap();
                if !served_lanes.contains(&pos) {
                    served_lanes.push(pos);
                }
                let pos = outgoing_lanes.iter().position(|&l| l == to).unwrap();
                if !downstream_lanes.contains(&pos) {
                    downstream_lanes.push(pos);
                }
            }
        }
        phases.push(Phase {
            name: p.name.clone(),
            green: p.green.clone(),
            transition,
            min_green_s,
            max_green_s,
            program_green_s,
            served_lanes,
            downstream_lanes,
        });
    }
    Ok(phases)
}

/// The transition after phase `p`: its `transitions`, or its yellow and all-red; zero-length
/// stages are left out. Errors name the key.
fn transition_of(file: &ScenarioFile, p: &PhaseFile) -> Result<Vec<Stage>, (&'static str, String)> {
    if let Some(list) = &p.transitions {
        for key in [
            ("yellow", p.yellow.is_some()),
            ("yellow_s", p.yellow_s.is_some()),
            ("all_red_s", p.all_red_s.is_some()),
        ] {
            if key.1 {
                return Err((
                    key.0,
                    "is given together with `transitions`; expected one or the other (`transitions` lists every state after the green)".into(),
                ));
            }
        }
        return Ok(list.iter().filter(|s| s.duration_s > 0).cloned().collect());
    }
    let yellow = p
        .yellow
        .clone()
        .unwrap_or_else(|| p.green.replace(['G', 'g'], "y"));
    let all_red = yellow.replace('y', "r");
    Ok([
        Stage {
            state: yellow,
            duration_s: p.yellow_s.unwrap_or(file.yellow_s),
        },
        Stage {
            state: all_red,
            duration_s: p.all_red_s.unwrap_or(file.all_red_s),
        },
    ]
    .into_iter()
    .filter(|s| s.duration_s > 0)
    .collect())
}
