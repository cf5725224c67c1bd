//! Reader for SUMO `.net.xml` networks: the engine's only source of geometry.
//!
//! Only what a single signalised junction needs is kept: lanes (with internal junction lanes),
//! their lengths and speed limits, connections with their `via` internal lanes and traffic-light
//! link indices, and the traffic lights' ids.

use std::collections::HashMap;
use std::path::Path;

use crate::error::{ScenarioError, read_text};
use crate::junction::{InternalJunction, Junction, parse_junctions};
use crate::tls::{TlProgram, parse_programs};

/// Index of a lane in [`Net::lanes`].
pub type LaneId = usize;

/// One lane of the network.
#[derive(Debug, Clone, PartialEq)]
pub struct Lane {
    /// SUMO lane id, e.g. `W2C_0` or `:C_11_0`.
    pub id: String,
    /// Id of the edge the lane belongs to.
    pub edge: String,
    /// Lane index on its edge (0 = rightmost).
    pub index: usize,
    /// Length, m.
    pub length_m: f64,
    /// Speed limit, m/s.
    pub speed_mps: f64,
    /// True for internal junction lanes (edge `function="internal"`).
    pub internal: bool,
    /// The lane's centre line, (x, y) in metres.
    pub shape: Vec<(f64, f64)>,
    /// Lane width (SUMO's default 3.2 m when the net does not say).
    pub width_m: f64,
    /// The vehicle classes the lane allows (`allow`), or `None` for every class but those in
    /// `disallow`.
    pub allow: Option<Vec<String>>,
    /// The vehicle classes the lane refuses (`disallow`).
    pub disallow: Vec<String>,
}

impl Lane {
    /// Whether vehicles of SUMO class `vclass` may use the lane.
    pub fn allows(&self, vclass: &str) -> bool {
        let listed = |list: &[String]| list.iter().any(|c| c == vclass || c == "all");
        match &self.allow {
            Some(list) => listed(list),
            None => !listed(&self.disallow),
        }
    }
}

/// A normal edge (not internal): its junctions and lanes.
#[derive(Debug, Clone, PartialEq)]
pub struct Edge {
    /// Edge id.
    pub id: String,
    /// The junction the edge leaves.
    pub from: String,
    /// The junction the edge enters.
    pub to: String,
    /// Its lanes, rightmost first.
    pub lanes: Vec<LaneId>,
}

/// A lane-to-lane connection. Connections from a normal lane go through `via` (the first internal
/// lane); internal lanes connect on to the next internal lane or to the outgoing lane.
#[derive(Debug, Clone, PartialEq)]
pub struct Connection {
    /// The lane the connection leaves.
    pub from: LaneId,
    /// The lane it enters.
    pub to: LaneId,
    /// The first internal lane it drives, if any.
    pub via: Option<LaneId>,
    /// Traffic light controlling this connection and the link index in its state string.
    pub tl: Option<(String, usize)>,
    /// SUMO turn direction (`s`, `r`, `l`, `t`, ...).
    pub dir: String,
    /// SUMO link state when no signal controls it (`M` major, `m` minor, `=`, `s`, `w`, `o`,
    /// `O`, ...).
    pub state: String,
    /// How far before the link a vehicle on a minor link sees its foes (`visibility`, SUMO's
    /// default 4.5 m), m.
    pub visibility_m: f64,
}

impl Connection {
    /// Whether the link has no priority of its own (SUMO's router adds a penalty to such links
    /// at unsignalised junctions).
    pub fn is_minor(&self) -> bool {
        self.state != "M"
    }
}

/// A parsed SUMO network.
#[derive(Debug, Clone, PartialEq)]
pub struct Net {
    /// Every lane, normal and internal, in file order.
    pub lanes: Vec<Lane>,
    /// Every connection, in file order.
    pub connections: Vec<Connection>,
    /// Traffic-light ids with the number of links each controls (max link index + 1); each
    /// has a `<tlLogic>` whose states have that many characters.
    pub traffic_lights: Vec<(String, usize)>,
    /// The signal programs (`<tlLogic>`), in file order.
    pub programs: Vec<TlProgram>,
    /// The junctions (not the internal ones), with their right-of-way tables.
    pub junctions: Vec<Junction>,
    /// The internal junctions: where turns that yield wait inside a junction.
    pub internal_junctions: Vec<InternalJunction>,
    /// The normal edges, in file order.
    pub edges: Vec<Edge>,
    lane_index: HashMap<String, LaneId>,
}

impl Net {
    /// Reads a `.net.xml` file.
    pub fn from_file(path: &Path) -> Result<Net, ScenarioError> {
        let text = read_text(path, "a SUMO .net.xml file built by netconvert")?;
        Net::parse(&text, &path.display().to_string())
    }

    /// Parses the text of a `.net.xml`; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Net, ScenarioError> {
        let doc = roxmltree::Document::parse(text).map_err(|e| match e {
            // the position roxmltree gives is not where the text stops
            roxmltree::Error::UnexpectedEndOfStream => ScenarioError::Net {
                path: origin.to_string(),
                line: Some(text.lines().count().max(1)),
                message: "the file ends in the middle of the XML (truncated?); expected a complete SUMO .net.xml file".into(),
            },
            e => ScenarioError::Net {
                path: origin.to_string(),
                line: Some(e.pos().row as usize),
                message: format!("not well-formed XML ({e}); expected a SUMO .net.xml file"),
            },
        })?;
        let root = doc.root_element();
        if root.tag_name().name() != "net" {
            return Err(ScenarioError::Net {
                path: origin.to_string(),
                line: Some(1),
                message: format!(
                    "root element is <{}>, expected <net> (a SUMO .net.xml file)",
                    root.tag_name().name()
                ),
            });
        }
        let line_of = |n: roxmltree::Node| doc.text_pos_at(n.range().start).row as usize;
        let err = |n: roxmltree::Node, message: String| ScenarioError::Net {
            path: origin.to_string(),
            line: Some(line_of(n)),
            message,
        };
        let attr = |n: roxmltree::Node, name: &str| -> Result<String, ScenarioError> {
            n.attribute(name).map(str::to_string).ok_or_else(|| {
                err(
                    n,
                    format!("<{}> lacks the attribute `{name}`", n.tag_name().name()),
                )
            })
        };
        let num = |n: roxmltree::Node, name: &str| -> Result<f64, ScenarioError> {
            let s = attr(n, name)?;
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| err(n, format!("attribute `{name}`=\"{s}\" is not a number")))
        };

        let mut lanes = Vec::new();
        let mut edges = Vec::new();
        let mut lane_index = HashMap::new();
        for edge in root.children().filter(|n| n.has_tag_name("edge")) {
            let edge_id = attr(edge, "id")?;
            let internal = edge.attribute("function") == Some("internal");
            if !internal {
                edges.push(Edge {
                    id: edge_id.clone(),
                    from: edge.attribute("from").unwrap_or("").to_string(),
                    to: edge.attribute("to").unwrap_or("").to_string(),
                    lanes: Vec::new(),
                });
            }
            for lane in edge.children().filter(|n| n.has_tag_name("lane")) {
                let id = attr(lane, "id")?;
                let index = attr(lane, "index")?
                    .parse::<usize>()
                    .map_err(|_| err(lane, "attribute `index` is not a lane index".into()))?;
                let length_m = num(lane, "length")?;
                let speed_mps = num(lane, "speed")?;
                if length_m <= 0.0 || speed_mps <= 0.0 {
                    return Err(err(
                        lane,
                        format!("lane `{id}` needs a positive length and speed"),
                    ));
                }
                let shape_text = attr(lane, "shape")?;
                let shape: Option<Vec<(f64, f64)>> = shape_text
                    .split_whitespace()
                    .map(|p| {
                        let (x, y) = p.split_once(',')?;
                        Some((x.parse().ok()?, y.parse().ok()?))
                    })
                    .collect();
                let shape = shape.filter(|s| s.len() >= 2).ok_or_else(|| {
                    err(
                        lane,
                        format!("lane `{id}` has a malformed shape; expected \"x,y x,y ...\""),
                    )
                })?;
                let width_m = match lane.attribute("width") {
                    Some(_) => num(lane, "width")?,
                    None => 3.2,
                };
                let list = |name: &str| -> Vec<String> {
                    lane.attribute(name)
                        .unwrap_or("")
                        .split_whitespace()
                        .map(str::to_string)
                        .collect()
                };
                let allow = lane.attribute("allow").map(|_| list("allow"));
                let disallow = list("disallow");
                if !internal && let Some(e) = edges.last_mut() {
                    e.lanes.push(lanes.len());
                }
                lane_index.insert(id.clone(), lanes.len());
                lanes.push(Lane {
                    id,
                    edge: edge_id.clone(),
                    index,
                    length_m,
                    speed_mps,
                    internal,
                    shape,
                    width_m,
                    allow,
                    disallow,
                });
            }
        }
        if lanes.is_empty() {
            return Err(ScenarioError::Net {
                path: origin.to_string(),
                line: None,
                message: "the network has no lanes; expected <edge> elements with <lane> children"
                    .into(),
            });
        }

        let lane_of =
            |n: roxmltree::Node, edge: &str, idx: &str| -> Result<LaneId, ScenarioError> {
                let id = format!("{edge}_{idx}");
                lane_index
                    .get(&id)
                    .copied()
                    .ok_or_else(|| err(n, format!("connection refers to unknown lane `{id}`")))
            };
        // each traffic light's program: (id, characters of its states, its element)
        let mut logics: Vec<(String, usize, roxmltree::Node)> = Vec::new();
        for tl in root.children().filter(|n| n.has_tag_name("tlLogic")) {
            let id = attr(tl, "id")?;
            let mut len = None;
            for phase in tl.children().filter(|n| n.has_tag_name("phase")) {
                let n = attr(phase, "state")?.chars().count();
                if len.is_some_and(|l| l != n) {
                    return Err(err(
                        phase,
                        format!(
                            "<phase> of tlLogic `{id}` has a {n}-character state, the one before it {}; expected one character per link in every phase",
                            len.unwrap_or(0)
                        ),
                    ));
                }
                len = Some(n);
            }
            let Some(len) = len else {
                return Err(err(tl, format!("tlLogic `{id}` has no <phase>")));
            };
            if !logics.iter().any(|(other, _, _)| *other == id) {
                logics.push((id, len, tl));
            }
        }
        let mut connections = Vec::new();
        let mut tls: Vec<(String, usize)> = Vec::new();
        let mut connection_nodes = Vec::new();
        for c in root.children().filter(|n| n.has_tag_name("connection")) {
            let from_edge = attr(c, "from")?;
            let to_edge = attr(c, "to")?;
            let from = lane_of(c, &from_edge, &attr(c, "fromLane")?)?;
            let to = lane_of(c, &to_edge, &attr(c, "toLane")?)?;
            let via = match c.attribute("via") {
                Some(v) => Some(lane_index.get(v).copied().ok_or_else(|| {
                    err(c, format!("connection refers to unknown via lane `{v}`"))
                })?),
                None => None,
            };
            let tl = match (c.attribute("tl"), c.attribute("linkIndex")) {
                (Some(tl), Some(ix)) => {
                    let ix = ix
                        .parse::<usize>()
                        .map_err(|_| err(c, format!("linkIndex `{ix}` is not an index")))?;
                    let Some((_, len, logic)) = logics.iter().find(|(id, _, _)| id == tl) else {
                        return Err(err(
                            c,
                            format!(
                                "the connection is controlled by traffic light `{tl}`, but the net has no <tlLogic id=\"{tl}\">; expected a net built by netconvert with its traffic-light program"
                            ),
                        ));
                    };
                    if ix >= *len {
                        return Err(err(
                            c,
                            format!(
                                "linkIndex=\"{ix}\" is out of range: tlLogic `{tl}` (line {}) has {len}-character states, for links 0 to {}",
                                line_of(*logic),
                                len - 1
                            ),
                        ));
                    }
                    match tls.iter_mut().find(|(id, _)| id == tl) {
                        Some((_, n)) => *n = (*n).max(ix + 1),
                        None => tls.push((tl.to_string(), ix + 1)),
                    }
                    Some((tl.to_string(), ix))
                }
                _ => None,
            };
            connections.push(Connection {
                from,
                to,
                via,
                tl,
                dir: c.attribute("dir").unwrap_or("s").to_string(),
                state: c.attribute("state").unwrap_or("M").to_string(),
                visibility_m: c
                    .attribute("visibility")
                    .and_then(|v| v.parse::<f64>().ok())
                    .unwrap_or(4.5),
            });
            connection_nodes.push(c);
        }
        for (id, n) in &tls {
            let (_, len, logic) = logics
                .iter()
                .find(|(l, _, _)| l == id)
                .expect("checked per connection");
            if len != n {
                return Err(err(
                    *logic,
                    format!(
                        "tlLogic `{id}` has {len}-character states but its connections use link indices 0 to {}; expected one character per link",
                        n - 1
                    ),
                ));
            }
        }
        let programs = parse_programs(&doc, root, origin)?;
        let (junctions, internal_junctions) = parse_junctions(
            &doc,
            root,
            origin,
            &|id| lane_index.get(id).copied(),
            &connections,
        )?;
        Ok(Net {
            junctions,
            internal_junctions,
            edges,
            lanes,
            connections,
            traffic_lights: tls,
            programs,
            lane_index,
        })
    }

    /// Looks a lane up by its SUMO id.
    pub fn lane(&self, id: &str) -> Option<LaneId> {
        self.lane_index.get(id).copied()
    }

    /// The normal edge of this id.
    pub fn edge(&self, id: &str) -> Option<&Edge> {
        self.edges.iter().find(|e| e.id == id)
    }

    /// Whether an edge of this id exists.
    pub fn has_edge(&self, edge: &str) -> bool {
        self.lanes.iter().any(|l| l.edge == edge)
    }

    /// The lanes a vehicle drives from `from` (a normal lane) into the edge `to_edge`:
    /// `[from, internal lanes..., outgoing lane]`, or `None` when no connection exists.
    pub fn lane_path(&self, from: LaneId, to_edge: &str) -> Option<Vec<LaneId>> {
        let c = self
            .connections
            .iter()
            .find(|c| c.from == from && self.lanes[c.to].edge == to_edge)?;
        let mut path = vec![from];
        let mut via = c.via;
        while let Some(v) = via {
            path.push(v);
            // internal lanes continue through the connection whose `from` is the internal lane
            let next = self.connections.iter().find(|n| n.from == v)?;
            via = next.via;
        }
        path.push(c.to);
        Some(path)
    }

    /// The lanes a vehicle drives from `from` (a normal lane of `edges[0]`) along the route
    /// `edges` without changing lanes: [`Net::lane_path`] from each edge into the next, each
    /// continuing from the lane the last one ended on. `None` when some lane on the way has no
    /// connection into the next edge, or (after the first edge) more than one: there the lane a
    /// vehicle takes is SUMO's lane-changing model's choice.
    pub fn route_lane_path(&self, from: LaneId, edges: &[String]) -> Option<Vec<LaneId>> {
        let mut path = vec![from];
        for (k, edge) in edges.iter().enumerate().skip(1) {
            let last = *path.last().expect("non-empty");
            if k > 1
                && self
                    .connections
                    .iter()
                    .filter(|c| c.from == last && self.lanes[c.to].edge == *edge)
                    .count()
                    != 1
            {
                return None;
            }
            let step = self.lane_path(last, edge)?;
            path.extend_from_slice(&step[1..]);
        }
        Some(path)
    }

    /// The traffic-light connection leaving `from` towards `to_edge`, if signalised.
    pub fn link_index(&self, from: LaneId, to_edge: &str, tl: &str) -> Option<usize> {
        self.connections
            .iter()
            .find(|c| c.from == from && self.lanes[c.to].edge == to_edge)
            .and_then(|c| c.tl.as_ref())
            .filter(|(id, _)| id == tl)
            .map(|(_, ix)| *ix)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_default_net() {
        let net = Net::parse(crate::DEFAULT_NET_XML, "default").unwrap();
        let w2c0 = net.lane("W2C_0").unwrap();
        assert!((net.lanes[w2c0].length_m - 489.6).abs() < 1e-9);
        assert!((net.lanes[w2c0].speed_mps - 16.67).abs() < 1e-9);
        assert_eq!(net.traffic_lights, vec![("C".to_string(), 14)]);
        // left turns cross the opposing through traffic: two internal lanes
        let path = net.lane_path(net.lane("W2C_3").unwrap(), "C2N").unwrap();
        let ids: Vec<&str> = path.iter().map(|&l| net.lanes[l].id.as_str()).collect();
        assert_eq!(ids, vec!["W2C_3", ":C_13_0", ":C_17_0", "C2N_1"]);
        assert_eq!(
            net.link_index(net.lane("W2C_3").unwrap(), "C2N", "C"),
            Some(13)
        );
        let right = net.lane_path(net.lane("S2C_0").unwrap(), "C2E").unwrap();
        assert_eq!(right.len(), 3);
        assert!((net.lanes[right[1]].length_m - 9.03).abs() < 1e-9);
        assert!((net.lanes[right[1]].speed_mps - 6.51).abs() < 1e-9);
    }

    #[test]
    fn malformed_xml_names_file_and_line() {
        let e = Net::parse("<net>\n<edge id='a'>\n</net>", "bad.net.xml").unwrap_err();
        let m = e.to_string();
        assert!(m.contains("bad.net.xml"), "{m}");
        assert!(m.contains("line"), "{m}");
    }
}
