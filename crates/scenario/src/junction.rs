//! Junctions as a SUMO network stores them: type, incoming lanes and the right-of-way table
//! (`<request index response foes>`), whose rows are indexed by the junction's links in the
//! order SUMO builds them: incoming lanes as `incLanes` lists them, each lane's connections in
//! file order.

use crate::error::ScenarioError;
use crate::net::{Connection, LaneId};

/// One row of a junction's right-of-way table.
#[derive(Debug, Clone, PartialEq)]
pub struct Request {
    /// Bit `j` (from the right of the net's string): this link yields to link `j`.
    pub response: Vec<bool>,
    /// Bit `j`: this link conflicts with link `j` (crossing or merging).
    pub foes: Vec<bool>,
    /// Whether vehicles may wait inside the junction (an internal junction).
    pub cont: bool,
}

/// A `<junction>` of the net.
#[derive(Debug, Clone, PartialEq)]
pub struct Junction {
    /// Junction id.
    pub id: String,
    /// `type`: `traffic_light`, `priority`, `right_before_left`, `dead_end`, `internal`, ...
    pub kind: String,
    /// The lanes that end at the junction, in SUMO's order.
    pub inc_lanes: Vec<LaneId>,
    /// The right-of-way table, one row per link.
    pub requests: Vec<Request>,
    /// For each row of `requests`, the index of its connection in [`crate::Net::connections`].
    pub links: Vec<usize>,
}

/// A request row's bit string, rightmost character = link 0.
fn bits(s: &str) -> Option<Vec<bool>> {
    s.chars()
        .rev()
        .map(|c| match c {
            '0' => Some(false),
            '1' => Some(true),
            _ => None,
        })
        .collect()
}

/// Reads every `<junction>` of `root`; `lane_index` resolves lane ids.
pub(crate) fn parse_junctions(
    doc: &roxmltree::Document<'_>,
    root: roxmltree::Node<'_, '_>,
    origin: &str,
    lane_of: &dyn Fn(&str) -> Option<LaneId>,
    connections: &[Connection],
) -> Result<Vec<Junction>, ScenarioError> {
    let err = |n: roxmltree::Node, message: String| ScenarioError::Net {
        path: origin.to_string(),
        line: Some(doc.text_pos_at(n.range().start).row as usize),
        message,
    };
    let mut out = Vec::new();
    for j in root.children().filter(|n| n.has_tag_name("junction")) {
        let id = j
            .attribute("id")
            .ok_or_else(|| err(j, "<junction> lacks the attribute `id`".into()))?;
        let kind = j.attribute("type").unwrap_or("priority").to_string();
        if kind == "internal" {
            continue;
        }
        let inc_lanes: Vec<LaneId> = j
            .attribute("incLanes")
            .unwrap_or("")
            .split_whitespace()
            .map(|l| {
                lane_of(l).ok_or_else(|| {
                    err(
                        j,
                        format!("junction `{id}` names the unknown incoming lane `{l}`"),
                    )
                })
            })
            .collect::<Result<_, _>>()?;
        let mut requests = Vec::new();
        for r in j.children().filter(|n| n.has_tag_name("request")) {
            let row = |name: &str| -> Result<Vec<bool>, ScenarioError> {
                let s = r.attribute(name).unwrap_or("");
                bits(s).ok_or_else(|| {
                    err(
                        r,
                        format!("<request> attribute `{name}`=\"{s}\" is not a string of 0 and 1"),
                    )
                })
            };
            requests.push(Request {
                response: row("response")?,
                foes: row("foes")?,
                cont: r.attribute("cont") == Some("1"),
            });
        }
        let links: Vec<usize> = inc_lanes
            .iter()
            .flat_map(|&lane| {
                connections
                    .iter()
                    .enumerate()
                    .filter(move |(_, c)| c.from == lane)
                    .map(|(i, _)| i)
            })
            .collect();
        if !requests.is_empty() && requests.len() != links.len() {
            return Err(err(
                j,
                format!(
                    "junction `{id}` has {} <request> rows but its incoming lanes have {} connections; expected one row per connection (rebuild the net with netconvert)",
                    requests.len(),
                    links.len()
                ),
            ));
        }
        out.push(Junction {
            id: id.to_string(),
            kind,
            inc_lanes,
            requests,
            links,
        });
    }
    Ok(out)
}
