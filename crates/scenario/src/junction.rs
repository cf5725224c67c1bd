//! Junctions as a SUMO network stores them: the right-of-way table
//! (`<request index response foes>`), whose rows are indexed by the junction's links in the
//! order SUMO builds them: incoming lanes as `incLanes` lists them, each lane's connections in
//! file order. This is the net's one reader of the `<request>` rows; the traffic light's
//! conflicts ([`Net::tl_link_conflicts`], [`Net::tl_link_foes`]) are read from what it keeps.

use crate::error::ScenarioError;
use crate::net::{Connection, LaneId, Net};

/// One row of a junction's right-of-way table.
#[derive(Debug, Clone, PartialEq)]
pub struct Request {
    /// Bit `j` (from the right of the net's string): this link yields to link `j`.
    pub response: Vec<bool>,
    /// Bit `j`: this link conflicts with link `j` (crossing or merging).
    pub foes: Vec<bool>,
    /// Whether the link's vehicles may enter the junction and wait inside it, at an internal
    /// junction (`cont="1"`: a turn that yields halfway, e.g. a permissive left).
    pub cont: bool,
}

/// A `<junction>` of the net.
#[derive(Debug, Clone, PartialEq)]
pub struct Junction {
    /// Junction id.
    pub id: String,
    /// The right-of-way table, one row per link.
    pub requests: Vec<Request>,
    /// For each row of `requests`, the index of its connection in [`crate::Net::connections`].
    pub links: Vec<usize>,
    /// The junction's internal lanes (`intLanes`), one per link in row order.
    pub int_lanes: Vec<LaneId>,
}

/// An internal junction (`type="internal"`): the point inside a junction where a turn that
/// yields (a permissive left, say) waits for its foes.
#[derive(Debug, Clone, PartialEq)]
pub struct InternalJunction {
    /// Junction id (`:C_12_0`).
    pub id: String,
    /// `incLanes`: first the internal lane that waits here, then the lanes whose links it
    /// yields to.
    pub inc_lanes: Vec<LaneId>,
    /// `intLanes`: the internal lanes of the foes it waits for.
    pub int_lanes: Vec<LaneId>,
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

/// Reads every `<junction>` of `root` (the internal ones apart); `lane_index` resolves lane ids.
pub(crate) fn parse_junctions(
    doc: &roxmltree::Document<'_>,
    root: roxmltree::Node<'_, '_>,
    origin: &str,
    lane_of: &dyn Fn(&str) -> Option<LaneId>,
    connections: &[Connection],
) -> Result<(Vec<Junction>, Vec<InternalJunction>), ScenarioError> {
    let err = |n: roxmltree::Node, message: String| ScenarioError::Net {
        path: origin.to_string(),
        line: Some(doc.text_pos_at(n.range().start).row as usize),
        message,
    };
    let mut out = Vec::new();
    let mut internal = Vec::new();
    for j in root.children().filter(|n| n.has_tag_name("junction")) {
        let id = j
            .attribute("id")
            .ok_or_else(|| err(j, "<junction> lacks the attribute `id`".into()))?;
        let lanes = |attr: &str, what: &str| -> Result<Vec<LaneId>, ScenarioError> {
            j.attribute(attr)
                .unwrap_or("")
                .split_whitespace()
                .map(|l| {
                    lane_of(l).ok_or_else(|| {
                        err(j, format!("junction `{id}` names the unknown {what} `{l}`"))
                    })
                })
                .collect()
        };
        let inc_lanes = lanes("incLanes", "incoming lane")?;
        let int_lanes = lanes("intLanes", "internal lane")?;
        if j.attribute("type") == Some("internal") {
            internal.push(InternalJunction {
                id: id.to_string(),
                inc_lanes,
                int_lanes,
            });
            continue;
        }
        let mut rows = Vec::new();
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
            let request = Request {
                response: row("response")?,
                foes: row("foes")?,
                cont: r.attribute("cont") == Some("1"),
            };
            rows.push((r, request));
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
        if !rows.is_empty() && rows.len() != links.len() {
            return Err(err(
                j,
                format!(
                    "junction `{id}` has {} <request> rows but its incoming lanes have {} connections; expected one row per connection (rebuild the net with netconvert)",
                    rows.len(),
                    links.len()
                ),
            ));
        }
        let n = links.len();
        let mut indexed = Vec::with_capacity(rows.len());
        for (r, request) in rows {
            let index = r
                .attribute("index")
                .and_then(|i| i.parse::<usize>().ok())
                .filter(|&i| i < n)
                .ok_or_else(|| {
                    err(
                        r,
                        format!("<request> needs an `index` below the junction's {n} links"),
                    )
                })?;
            if request.foes.len() != n {
                return Err(err(
                    r,
                    format!(
                        "<request index=\"{index}\"> has foes=\"{}\"; expected {n} characters 0 or 1, one per link of the junction",
                        r.attribute("foes").unwrap_or("")
                    ),
                ));
            }
            indexed.push((index, request));
        }
        // SUMO places each row by its `index`
        indexed.sort_by_key(|(index, _)| *index);
        let requests = indexed.into_iter().map(|(_, r)| r).collect();
        out.push(Junction {
            id: id.to_string(),
            requests,
            links,
            int_lanes,
        });
    }
    Ok((out, internal))
}

impl Net {
    /// The index of connection `conn` among traffic light `tl`'s links, if it is one of them.
    fn tl_index(&self, tl: &str, conn: usize) -> Option<usize> {
        match &self.connections[conn].tl {
            Some((t, i)) if t == tl => Some(*i),
            _ => None,
        }
    }

    /// For link `ix` of traffic light `tl`: the traffic light's links it conflicts with
    /// (`foes`) and those it must yield to (`response`), by link index, from the right-of-way
    /// table of the junction its connection enters. Empty when the net has no table for it.
    pub fn tl_link_conflicts(&self, tl: &str, ix: usize) -> (Vec<usize>, Vec<usize>) {
        let tl_index = |conn: usize| self.tl_index(tl, conn);
        for j in &self.junctions {
            let Some(row) = j.links.iter().position(|&c| tl_index(c) == Some(ix)) else {
                continue;
            };
            let Some(req) = j.requests.get(row) else {
                continue;
            };
            let pick = |bits: &[bool]| -> Vec<usize> {
                bits.iter()
                    .enumerate()
                    .filter(|(_, b)| **b)
                    .filter_map(|(k, _)| j.links.get(k).and_then(|&c| tl_index(c)))
                    .collect()
            };
            return (pick(&req.foes), pick(&req.response));
        }
        (Vec::new(), Vec::new())
    }

    /// The pairs `(i, j)`, `i < j`, of traffic light `tl`'s links whose paths conflict: the
    /// `foes` of the junctions' right-of-way tables, junction by junction, row by row.
    pub fn tl_link_foes(&self, tl: &str) -> Vec<(usize, usize)> {
        let mut pairs = Vec::new();
        for j in &self.junctions {
            for (row, req) in j.requests.iter().enumerate() {
                let Some(a) = self.tl_index(tl, j.links[row]) else {
                    continue;
                };
                for (k, _) in req.foes.iter().enumerate().filter(|(_, f)| **f) {
                    if let Some(b) = self.tl_index(tl, j.links[k])
                        && a != b
                        && !pairs.contains(&(a.min(b), a.max(b)))
                    {
                        pairs.push((a.min(b), a.max(b)));
                    }
                }
            }
        }
        pairs
    }
}

#[cfg(test)]
mod tests {
    use crate::Net;

    #[test]
    fn the_default_nets_foes_are_read_row_by_row() {
        let net = Net::parse(crate::DEFAULT_NET_XML, "default").unwrap();
        let foes = net.tl_link_foes("C");
        assert_eq!(foes.len(), 26);
        assert_eq!(&foes[..4], &[(1, 4), (1, 5), (1, 9), (1, 10)]);
        assert_eq!(foes.last(), Some(&(9, 13)));
        assert!(net.tl_link_foes("no such light").is_empty());
        // link 2 (a left turn) crosses 4 5 6 7... and yields to some of them
        let (with, yields) = net.tl_link_conflicts("C", 2);
        assert!(with.contains(&4) && yields.iter().all(|y| with.contains(y)));
    }

    #[test]
    fn a_request_without_an_index_or_with_a_short_foes_row_is_an_error() {
        let row =
            r#"<request index="1"  response="11110000110000" foes="11111000110000" cont="0"/>"#;
        assert!(crate::DEFAULT_NET_XML.contains(row));
        let bad = |with: &str| {
            Net::parse(&crate::DEFAULT_NET_XML.replace(row, with), "bad.net.xml")
                .unwrap_err()
                .to_string()
        };
        let m = bad(r#"<request response="11110000110000" foes="11111000110000" cont="0"/>"#);
        assert!(
            m.contains("bad.net.xml")
                && m.contains("needs an `index` below the junction's 14 links"),
            "{m}"
        );
        let m =
            bad(r#"<request index="1" response="11110000110000" foes="1111000110000" cont="0"/>"#);
        assert!(
            m.contains("has foes=\"1111000110000\"; expected 14 characters 0 or 1"),
            "{m}"
        );
        let m =
            bad(r#"<request index="1" response="11110000110000" foes="1111x000110000" cont="0"/>"#);
        assert!(
            m.contains("`foes`=\"1111x000110000\" is not a string of 0 and 1"),
            "{m}"
        );
    }
}
