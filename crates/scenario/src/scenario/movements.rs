//! The movements of a scenario file (or, when it lists none, one per pair of edges the
//! traffic light connects), checked against the net: edges and lanes that exist, a lane and a
//! destination in one movement only, and a connection for every lane.

use std::collections::BTreeMap;

use super::{FieldErr, Link, Movement};
use crate::error::ScenarioError;
use crate::file::{MovementFile, ScenarioFile};
use crate::net::Net;

/// The scenario's movements, each with the lanes its vehicles drive.
pub(super) fn movements(
    file: &ScenarioFile,
    net: &Net,
    links: &[Link],
    net_origin: &str,
    field_err: FieldErr<'_>,
) -> Result<Vec<Movement>, ScenarioError> {
    let derived;
    let movement_files = if file.movements.is_empty() {
        derived = derive_movements(net, links);
        &derived
    } else {
        &file.movements
    };
    let mut movements = Vec::new();
    for (name, m) in movement_files {
        let field = format!("movements.{name}");
        if !net.has_edge(&m.from) {
            return Err(field_err(
                &format!("{field}.from"),
                format!("edge `{}` is not in the net {net_origin}", m.from),
            ));
        }
        if !net.has_edge(&m.to) {
            return Err(field_err(
                &format!("{field}.to"),
                format!("edge `{}` is not in the net {net_origin}", m.to),
            ));
        }
        if m.lanes.is_empty() {
            return Err(field_err(
                &format!("{field}.lanes"),
                "expected at least one lane index".into(),
            ));
        }
        let mut paths = Vec::new();
        for &ix in &m.lanes {
            let lane_id = format!("{}_{ix}", m.from);
            let lane = net.lane(&lane_id).ok_or_else(|| {
                let n = net.lanes.iter().filter(|l| l.edge == m.from).count();
                let has = if n == 1 {
                    "only lane 0".to_string()
                } else {
                    format!("lanes 0 to {}", n - 1)
                };
                field_err(
                    &format!("{field}.lanes"),
                    format!(
                        "lane `{lane_id}` is not in the net {net_origin} (edge `{}` has {has})",
                        m.from
                    ),
                )
            })?;
            if let Some(other) = movements.iter().find(|o: &&Movement| {
                o.from_edge == m.from && o.to_edge == m.to && o.lanes.contains(&ix)
            }) {
                return Err(field_err(
                    &format!("{field}.lanes"),
                    format!(
                        "lane `{lane_id}` towards `{}` is already movement `{}`'s; a lane and a destination belong to one movement (merge the two movements and their counts columns)",
                        m.to, other.name
                    ),
                ));
            }
            if m.lanes.iter().filter(|&&l| l == ix).count() > 1 {
                return Err(field_err(
                    &format!("{field}.lanes"),
                    format!("lane {ix} is listed twice; expected each lane index once"),
                ));
            }
            let path = net.lane_path(lane, &m.to).ok_or_else(|| {
                field_err(
                    &format!("{field}.lanes"),
                    format!(
                        "the net has no connection from lane `{lane_id}` to edge `{}`",
                        m.to
                    ),
                )
            })?;
            paths.push(path);
        }
        movements.push(Movement {
            name: name.clone(),
            from_edge: m.from.clone(),
            to_edge: m.to.clone(),
            lanes: m.lanes.clone(),
            paths,
        });
    }
    if movements.is_empty() {
        return Err(field_err(
            "movements",
            "expected at least one movement".into(),
        ));
    }
    Ok(movements)
}

/// One movement per (incoming edge, outgoing edge) pair of the traffic light's links, named
/// `from-to`, on every lane of the incoming edge that has such a link.
pub(crate) fn derive_movements(net: &Net, links: &[Link]) -> BTreeMap<String, MovementFile> {
    let mut out: BTreeMap<String, MovementFile> = Default::default();
    for &(_, from, to) in links {
        let (f, t) = (&net.lanes[from], &net.lanes[to]);
        let m = out
            .entry(format!("{}-{}", f.edge, t.edge))
            .or_insert_with(|| MovementFile {
                from: f.edge.clone(),
                to: t.edge.clone(),
                lanes: Vec::new(),
            });
        if !m.lanes.contains(&f.index) {
            m.lanes.push(f.index);
        }
    }
    for m in out.values_mut() {
        m.lanes.sort_unstable();
    }
    out
}
