//! Reading route files: the elements in file order, the types and routes they define for the
//! elements below them, and SUMO's rules for what it drops as it reads (unsorted vehicles,
//! `depart="now"`, vehicles before the run's begin).

use std::collections::HashMap;
use std::sync::Arc;

use super::flows::{self, to_ms};
use super::vtypes::{RouteType, parse_vtype};
use super::{DEFAULT_VTYPE, Item, RouteRef, RouteSet, TypeRef};
use crate::error::ScenarioError;
use crate::net::Net;
use crate::support::Refusal;

/// The state of reading: names defined so far.
pub(super) struct Reader<'n> {
    pub(super) net: &'n Net,
    pub(super) set: RouteSet,
    pub(super) type_ids: HashMap<String, TypeRef>,
    pub(super) route_ids: HashMap<String, RouteRef>,
}

pub(super) fn xml_err(origin: &str, line: usize, message: String) -> ScenarioError {
    ScenarioError::Net {
        path: origin.to_string(),
        line: Some(line),
        message,
    }
}

/// Weights from a `probabilities="…"` list (1 where missing or unreadable, as SUMO does).
fn weights(list: Option<&str>, n: usize) -> Vec<f64> {
    let given: Vec<f64> = list
        .unwrap_or("")
        .split_whitespace()
        .map(|p| p.parse().unwrap_or(1.0))
        .collect();
    (0..n)
        .map(|i| given.get(i).copied().unwrap_or(1.0))
        .collect()
}

/// Reads route files given as (origin, text), in order.
pub(super) fn read(
    files: &[(&str, &str)],
    net: &Net,
    begin_s: u32,
) -> Result<RouteSet, ScenarioError> {
    let mut default = parse_vtype(
        roxmltree::Document::parse("<vType/>")
            .expect("literal")
            .root_element(),
        "SUMO's default vehicle type".into(),
    )
    .expect("the default type parses");
    default.id = DEFAULT_VTYPE.into();
    let mut h = crate::Fnv::default();
    let mut r = Reader {
        net,
        set: RouteSet {
            origins: files.iter().map(|(o, _)| o.to_string()).collect(),
            types: vec![default],
            items: Vec::new(),
            warnings: Vec::new(),
            unsupported: Vec::new(),
            fingerprint: String::new(),
        },
        type_ids: HashMap::from([(DEFAULT_VTYPE.to_string(), TypeRef::One(0))]),
        route_ids: HashMap::new(),
    };
    for (origin, text) in files {
        h.write(text.as_bytes());
        r.file(origin, text, u64::from(begin_s) * 1000)?;
    }
    r.set.fingerprint = format!("{:016x}", h.finish());
    Ok(r.set)
}

impl Reader<'_> {
    fn file(&mut self, origin: &str, text: &str, begin_ms: u64) -> Result<(), ScenarioError> {
        let doc = roxmltree::Document::parse(text).map_err(|e| {
            xml_err(
                origin,
                e.pos().row as usize,
                format!("not well-formed XML ({e}); expected a SUMO route file"),
            )
        })?;
        let root = doc.root_element();
        if !matches!(root.tag_name().name(), "routes" | "additional") {
            return Err(xml_err(
                origin,
                1,
                format!(
                    "root element is <{}>, expected <routes> (a SUMO route file)",
                    root.tag_name().name()
                ),
            ));
        }
        let mut last_depart_ms = 0u64;
        self.children(&doc, root, origin, begin_ms, None, &mut last_depart_ms)
    }

    #[allow(clippy::too_many_arguments)]
    fn children(
        &mut self,
        doc: &roxmltree::Document<'_>,
        parent: roxmltree::Node<'_, '_>,
        origin: &str,
        begin_ms: u64,
        interval: Option<(u64, u64)>,
        last_depart_ms: &mut u64,
    ) -> Result<(), ScenarioError> {
        let line = |n: roxmltree::Node| doc.text_pos_at(n.range().start).row as usize;
        for n in parent.children().filter(|n| n.is_element()) {
            let at = format!("{origin}, line {}", line(n));
            let err = |m: String| xml_err(origin, line(n), m);
            let id = n.attribute("id").unwrap_or("").to_string();
            match n.tag_name().name() {
                "vType" => {
                    let t = parse_vtype(n, at.clone()).map_err(|(a, m)| {
                        err(format!("<vType id=\"{id}\"> attribute `{a}`: {m}"))
                    })?;
                    self.add_type(t);
                }
                "vTypeDistribution" => {
                    let mut members = Vec::new();
                    let mut w = Vec::new();
                    for c in n.children().filter(|c| c.has_tag_name("vType")) {
                        let t = parse_vtype(c, format!("{origin}, line {}", line(c)))
                            .map_err(|(a, m)| err(format!("<vType> attribute `{a}`: {m}")))?;
                        w.push(t.probability);
                        members.push(self.add_type(t));
                    }
                    if let Some(list) = n.attribute("vTypes") {
                        let names: Vec<&str> = list.split_whitespace().collect();
                        let given = weights(n.attribute("probabilities"), names.len());
                        for (name, p) in names.iter().zip(given) {
                            match self.type_ids.get(*name) {
                                Some(TypeRef::One(t)) => {
                                    members.push(*t);
                                    w.push(if n.attribute("probabilities").is_some() {
                                        p
                                    } else {
                                        self.set.types[*t].probability
                                    });
                                }
                                _ => {
                                    return Err(err(format!(
                                        "vTypeDistribution `{id}` names the unknown vType `{name}`"
                                    )));
                                }
                            }
                        }
                    }
                    if members.is_empty() {
                        return Err(err(format!("vTypeDistribution `{id}` has no member types")));
                    }
                    self.type_ids.insert(id, TypeRef::Dist(members, w));
                }
                "route" => {
                    let edges = self.edges_of(n, &err)?;
                    self.unsupported_children(n, &at, &id);
                    self.route_ids.insert(id, RouteRef::Edges(edges));
                }
                "routeDistribution" => {
                    let mut list = Vec::new();
                    let mut w = Vec::new();
                    for c in n.children().filter(|c| c.has_tag_name("route")) {
                        let edges = self.edges_of(c, &err)?;
                        if let Some(rid) = c.attribute("id") {
                            self.route_ids
                                .insert(rid.to_string(), RouteRef::Edges(edges.clone()));
                        }
                        w.push(
                            c.attribute("probability")
                                .and_then(|p| p.parse().ok())
                                .unwrap_or(1.0),
                        );
                        list.push(edges);
                    }
                    if let Some(names) = n.attribute("routes") {
                        let names: Vec<&str> = names.split_whitespace().collect();
                        let given = weights(n.attribute("probabilities"), names.len());
                        for (name, p) in names.iter().zip(given) {
                            match self.route_ids.get(*name) {
                                Some(RouteRef::Edges(e)) => {
                                    list.push(e.clone());
                                    w.push(p);
                                }
                                _ => {
                                    return Err(err(format!(
                                        "routeDistribution `{id}` names the unknown route `{name}`"
                                    )));
                                }
                            }
                        }
                    }
                    if list.is_empty() {
                        return Err(err(format!("routeDistribution `{id}` has no routes")));
                    }
                    self.route_ids.insert(id, RouteRef::Dist(list, w));
                }
                "vehicle" | "trip" => {
                    let depart = n.attribute("depart").unwrap_or("");
                    // `begin`: the run's begin (SUMO inserts such a vehicle then)
                    let parsed = if depart.trim() == "begin" {
                        Ok(begin_ms as f64 / 1000.0)
                    } else {
                        depart.trim().parse::<f64>()
                    };
                    let Ok(depart_s) = parsed else {
                        if matches!(depart, "now" | "triggered" | "containerTriggered" | "split") {
                            self.set.warnings.push(format!(
                                "{at}: vehicle `{id}` departs \"{depart}\": SUMO never inserts such a vehicle from a route file; left out"
                            ));
                            continue;
                        }
                        return Err(err(format!(
                            "<{}> `{id}`: depart \"{depart}\" is not a time in seconds",
                            n.tag_name().name()
                        )));
                    };
                    if !depart_s.is_finite() || depart_s < 0.0 {
                        return Err(err(format!(
                            "vehicle `{id}`: depart {depart_s} is not a time >= 0"
                        )));
                    }
                    let depart_ms = to_ms(depart_s);
                    if depart_ms < *last_depart_ms {
                        self.set.warnings.push(format!(
                            "{at}: vehicle `{id}` departs before the one above it; SUMO ignores vehicles out of departure order in a route file, and so does greentime"
                        ));
                        continue;
                    }
                    *last_depart_ms = depart_ms;
                    if depart_ms < begin_ms {
                        continue; // SUMO drops vehicles that depart before --begin
                    }
                    let common = self.common(n, &at, &err)?;
                    self.set.items.push(Item::Vehicle { common, depart_ms });
                }
                "flow" => {
                    let timing = flows::timing(n, interval, begin_ms, &err)?;
                    if timing.begin_ms < *last_depart_ms {
                        self.set.warnings.push(format!(
                            "{at}: flow `{id}` begins before the element above it; SUMO ignores it (route files must be sorted by departure), and so does greentime"
                        ));
                        continue;
                    }
                    *last_depart_ms = timing.begin_ms;
                    let common = self.common(n, &at, &err)?;
                    self.set.items.push(Item::Flow { common, timing });
                }
                "interval" => {
                    let b = n
                        .attribute("begin")
                        .and_then(|v| v.parse::<f64>().ok())
                        .map(to_ms);
                    let e = n
                        .attribute("end")
                        .and_then(|v| v.parse::<f64>().ok())
                        .map(to_ms);
                    let iv = Some((b.unwrap_or(0), e.unwrap_or(u64::MAX)));
                    self.children(doc, n, origin, begin_ms, iv, last_depart_ms)?;
                }
                other @ ("person" | "personFlow" | "container" | "containerFlow") => {
                    self.set.unsupported.push(Refusal {
                        feature: "persons and containers (pedestrians)".into(),
                        element: format!("<{other} id=\"{id}\"> at {at}"),
                        fix: crate::support::USE_SUMO.into(),
                    });
                }
                // infrastructure vehicles only refer to, and (in additional files) the signal
                // programs greentime reads elsewhere and the detectors and outputs that do not
                // change the traffic
                "param"
                | "busStop"
                | "parkingArea"
                | "chargingStation"
                | "containerStop"
                | "tlLogic"
                | "WAUT"
                | "wautSwitch"
                | "wautJunction"
                | "inductionLoop"
                | "e1Detector"
                | "instantInductionLoop"
                | "e2Detector"
                | "laneAreaDetector"
                | "e3Detector"
                | "entryExitDetector"
                | "edgeData"
                | "laneData"
                | "location"
                | "poly"
                | "poi" => {}
                other => {
                    self.set.unsupported.push(Refusal {
                        feature: format!("the route-file element <{other}>"),
                        element: format!("at {at}"),
                        fix: crate::support::USE_SUMO.into(),
                    });
                }
            }
        }
        Ok(())
    }

    /// Registers a type; returns its index.
    fn add_type(&mut self, t: RouteType) -> usize {
        let ix = self.set.types.len();
        self.type_ids.insert(t.id.clone(), TypeRef::One(ix));
        self.set.types.push(t);
        ix
    }

    /// `<stop>`s and other children of a vehicle or route the native engine does not model.
    pub(super) fn unsupported_children(&mut self, n: roxmltree::Node<'_, '_>, at: &str, id: &str) {
        for c in n.children().filter(|c| c.is_element()) {
            let name = c.tag_name().name();
            if !matches!(name, "param" | "route") {
                self.set.unsupported.push(Refusal {
                    feature: format!("<{name}> in a vehicle or route"),
                    element: format!("`{id}` at {at}"),
                    fix: crate::support::USE_SUMO.into(),
                });
            }
        }
    }

    /// The edges of a `<route>` (checked against the net).
    pub(super) fn edges_of(
        &self,
        n: roxmltree::Node<'_, '_>,
        err: &dyn Fn(String) -> ScenarioError,
    ) -> Result<Arc<Vec<String>>, ScenarioError> {
        let edges = crate::xml::words(n, "edges");
        if edges.is_empty() {
            return Err(err(
                "<route> has no `edges`; expected a list of edge ids".into()
            ));
        }
        if let Some(e) = edges.iter().find(|e| self.net.edge(e).is_none()) {
            return Err(err(format!(
                "route names the edge `{e}`, which is not in the net"
            )));
        }
        Ok(Arc::new(edges))
    }
}
