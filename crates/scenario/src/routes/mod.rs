//! Demand from SUMO route files, with SUMO 1.28's semantics: `<vType>`,
//! `<vTypeDistribution>`, `<route>`, `<routeDistribution>`, `<vehicle>`, `<trip>` and `<flow>`
//! (`vehsPerHour`, `period`, `period="exp(λ)"`, `probability`, `number`), the departure
//! attributes and SUMO's rules for unsorted files and begin times. A [`RouteSet`] is the files
//! as read; [`RouteSet::realise`] draws one run's vehicles from it (the random flows and
//! distributions from the run's seed), which both simulators then take, so that they see the
//! same vehicles (see `docs/scenario.md`).

pub mod depart;
pub mod flows;
pub mod routing;
pub mod vtypes;

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;

use crate::error::ScenarioError;
use crate::net::Net;
use crate::support::Refusal;
use depart::{DepartLane, DepartPos, DepartSpeed};
use flows::{FlowTiming, Repetition, departures_ms, to_ms};
use vtypes::{RouteType, parse_vtype};

/// Most vehicles one run may have (a busy intersection sees ~100,000 a day): a bound on memory
/// whatever the files say, the same as the counts' (SUMO holds them in ~1.7 GB).
pub const MAX_VEHICLES: usize = 400_000;

/// SUMO's default vehicle type id.
pub const DEFAULT_VTYPE: &str = "DEFAULT_VEHTYPE";

/// A type reference: a type, or a distribution over types.
#[derive(Debug, Clone, PartialEq)]
enum TypeRef {
    One(usize),
    Dist(Vec<usize>, Vec<f64>),
}

/// A route reference: edges, a distribution over edge lists, or a trip to route.
#[derive(Debug, Clone, PartialEq)]
enum RouteRef {
    Edges(Arc<Vec<String>>),
    Dist(Vec<Arc<Vec<String>>>, Vec<f64>),
}

/// What a vehicle, trip or flow shares.
#[derive(Debug, Clone, PartialEq)]
struct Common {
    id: String,
    vtype: TypeRef,
    route: RouteRef,
    lane: DepartLane,
    pos: DepartPos,
    speed: DepartSpeed,
    speed_factor: Option<f64>,
    origin: String,
}

#[derive(Debug, Clone, PartialEq)]
enum Item {
    Vehicle { common: Common, depart_ms: u64 },
    Flow { common: Common, timing: FlowTiming },
}

/// One vehicle of a run, ready to insert.
#[derive(Debug, Clone, PartialEq)]
pub struct Departure {
    /// Vehicle id (`flowId.k` for flow vehicles).
    pub id: String,
    /// When it is due, ms (inserted at the first step at or after it).
    pub depart_ms: u64,
    /// Index into [`Realisation::types`].
    pub vtype: usize,
    /// The route's edges.
    pub edges: Arc<Vec<String>>,
    /// `departLane` (`random` already drawn).
    pub lane: DepartLane,
    /// `departPos` (`random` already drawn).
    pub pos: DepartPos,
    /// `departSpeed`.
    pub speed: DepartSpeed,
    /// An explicit `speedFactor`, or `None` to draw one from the type.
    pub speed_factor: Option<f64>,
}

impl Departure {
    /// The step at which the vehicle is first tried, s.
    pub fn depart_step_s(&self) -> u32 {
        self.depart_ms.div_ceil(1000) as u32
    }
}

/// One run's vehicles, in SUMO's insertion order.
#[derive(Debug, Clone, PartialEq)]
pub struct Realisation {
    /// The vehicle types.
    pub types: Vec<RouteType>,
    /// The vehicles, by due step, then load order.
    pub departures: Vec<Departure>,
}

/// Route files as read.
#[derive(Debug, Clone)]
pub struct RouteSet {
    /// The files, in the order given.
    pub origins: Vec<String>,
    /// Every vehicle type defined (and SUMO's default type, first).
    pub types: Vec<RouteType>,
    items: Vec<Item>,
    /// Vehicles SUMO drops as it reads (unsorted, `depart="now"`, ...), each with its reason.
    pub warnings: Vec<String>,
    /// Elements the native engine does not model (persons, stops, ...).
    pub unsupported: Vec<Refusal>,
    /// FNV-1a of the files' texts.
    pub fingerprint: String,
}

fn xml_err(origin: &str, line: usize, message: String) -> ScenarioError {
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

/// Draws an index with the given weights (SUMO's `RandomDistributor::get`).
fn pick(weights: &[f64], rng: &mut Pcg64Mcg) -> usize {
    let total: f64 = weights.iter().sum();
    let mut x = rng.random::<f64>() * total;
    for (i, &w) in weights.iter().enumerate() {
        if x < w {
            return i;
        }
        x -= w;
    }
    weights.len() - 1
}

/// The state of reading: names defined so far.
struct Reader<'n> {
    net: &'n Net,
    set: RouteSet,
    type_ids: HashMap<String, TypeRef>,
    route_ids: HashMap<String, RouteRef>,
}

impl RouteSet {
    /// Reads route files (in SUMO's order: as given) against `net`; `begin_s` is the run's
    /// begin (vehicles before it are dropped as SUMO drops them).
    pub fn from_files(paths: &[&Path], net: &Net, begin_s: u32) -> Result<RouteSet, ScenarioError> {
        let mut texts = Vec::new();
        for p in paths {
            let text = std::fs::read_to_string(p).map_err(|e| ScenarioError::Io {
                path: p.display().to_string(),
                message: format!("{e}; expected a SUMO route file (.rou.xml)"),
            })?;
            texts.push((p.display().to_string(), text));
        }
        let refs: Vec<(&str, &str)> = texts
            .iter()
            .map(|(o, t)| (o.as_str(), t.as_str()))
            .collect();
        RouteSet::parse(&refs, net, begin_s)
    }

    /// Reads route files given as (origin, text).
    pub fn parse(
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

    /// Whether any vehicle or flow is defined.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// The vehicles of the run with `seed` over [`begin_s`, `end_s`): random flows,
    /// distributions, random lanes and positions drawn from the seed's streams.
    pub fn realise(
        &self,
        net: &Net,
        seed: u64,
        begin_s: u32,
        end_s: u32,
    ) -> Result<Realisation, ScenarioError> {
        let (begin_ms, end_ms) = (u64::from(begin_s) * 1000, u64::from(end_s) * 1000);
        // a stream per element, so that an element's vehicles do not depend on the others' nor
        // on the run's end (a shorter run is the start of a longer one)
        let stream = |kind: u64, order: usize| {
            Pcg64Mcg::seed_from_u64(crate::mix_seed(crate::mix_seed(seed, kind), order as u64))
        };
        // (due step, flows after file vehicles, item order, vehicle)
        let mut out: Vec<(u64, u8, usize, Departure)> = Vec::new();
        let too_many = || ScenarioError::Option {
            option: "--routes".into(),
            message: format!(
                "the route files make more than {MAX_VEHICLES} vehicles in [{begin_s}, {end_s}) s; shorten the horizon or thin the demand"
            ),
        };
        for (order, item) in self.items.iter().enumerate() {
            match item {
                Item::Vehicle { common, depart_ms } => {
                    if *depart_ms < begin_ms || *depart_ms >= end_ms {
                        continue;
                    }
                    if out.len() >= MAX_VEHICLES {
                        return Err(too_many());
                    }
                    let mut draw_rng = stream(5, order);
                    let d = self.draw(net, common, common.id.clone(), *depart_ms, &mut draw_rng);
                    out.push((depart_ms.div_ceil(1000), 0, order, d));
                }
                Item::Flow { common, timing } => {
                    let cap = MAX_VEHICLES - out.len();
                    let mut draw_rng = stream(5, order);
                    let times = departures_ms(timing, begin_ms, end_ms, cap, &mut stream(4, order))
                        .ok_or_else(too_many)?;
                    for (k, ms) in times.into_iter().enumerate() {
                        let d =
                            self.draw(net, common, format!("{}.{k}", common.id), ms, &mut draw_rng);
                        out.push((ms.div_ceil(1000), 1, order, d));
                    }
                }
            }
        }
        out.sort_by_key(|(step, kind, order, _)| (*step, *kind, *order));
        Ok(Realisation {
            types: self.types.clone(),
            departures: out.into_iter().map(|(_, _, _, d)| d).collect(),
        })
    }

    /// One vehicle: its type and route drawn, random lanes and positions resolved.
    fn draw(
        &self,
        net: &Net,
        c: &Common,
        id: String,
        depart_ms: u64,
        rng: &mut Pcg64Mcg,
    ) -> Departure {
        let vtype = match &c.vtype {
            TypeRef::One(t) => *t,
            TypeRef::Dist(types, w) => types[pick(w, rng)],
        };
        let edges = match &c.route {
            RouteRef::Edges(e) => e.clone(),
            RouteRef::Dist(list, w) => list[pick(w, rng)].clone(),
        };
        let first = net.edge(&edges[0]);
        let vclass = &self.types[vtype].vclass;
        let lane = match c.lane {
            DepartLane::Random => {
                let allowed: Vec<usize> = first
                    .map(|e| {
                        e.lanes
                            .iter()
                            .filter(|&&l| net.lanes[l].allows(vclass))
                            .map(|&l| net.lanes[l].index)
                            .collect()
                    })
                    .unwrap_or_default();
                if allowed.is_empty() {
                    DepartLane::Random
                } else {
                    DepartLane::Index(allowed[rng.random_range(0..allowed.len())])
                }
            }
            other => other,
        };
        let pos = match c.pos {
            DepartPos::Random => {
                let len = first.map_or(0.0, |e| net.lanes[e.lanes[0]].length_m);
                DepartPos::At((rng.random::<f64>() * len * 10_000.0).round() / 10_000.0)
            }
            other => other,
        };
        Departure {
            id,
            depart_ms,
            vtype,
            edges,
            lane,
            pos,
            speed: c.speed,
            speed_factor: c.speed_factor,
        }
    }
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
                    let timing = self.timing(n, interval, begin_ms, &err)?;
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
    fn unsupported_children(&mut self, n: roxmltree::Node<'_, '_>, at: &str, id: &str) {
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
    fn edges_of(
        &self,
        n: roxmltree::Node<'_, '_>,
        err: &dyn Fn(String) -> ScenarioError,
    ) -> Result<Arc<Vec<String>>, ScenarioError> {
        let edges: Vec<String> = n
            .attribute("edges")
            .unwrap_or("")
            .split_whitespace()
            .map(str::to_string)
            .collect();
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

    /// Type, route and departure attributes of a vehicle, trip or flow.
    fn common(
        &mut self,
        n: roxmltree::Node<'_, '_>,
        at: &str,
        err: &dyn Fn(String) -> ScenarioError,
    ) -> Result<Common, ScenarioError> {
        let id = n.attribute("id").unwrap_or("").to_string();
        if id.is_empty() {
            return Err(err(format!(
                "<{}> lacks the attribute `id`",
                n.tag_name().name()
            )));
        }
        let type_name = n.attribute("type").unwrap_or(DEFAULT_VTYPE);
        let vtype = self.type_ids.get(type_name).cloned().ok_or_else(|| {
            err(format!(
                "`{id}` has the unknown type `{type_name}`; define the <vType> above it"
            ))
        })?;
        self.unsupported_children(n, at, &id);
        let route = if let Some(r) = n.children().find(|c| c.has_tag_name("route")) {
            RouteRef::Edges(self.edges_of(r, err)?)
        } else if let Some(name) = n.attribute("route") {
            self.route_ids.get(name).cloned().ok_or_else(|| {
                err(format!(
                    "`{id}` names the unknown route `{name}`; define the <route> above it"
                ))
            })?
        } else if let (Some(from), Some(to)) = (n.attribute("from"), n.attribute("to")) {
            let via: Vec<String> = n
                .attribute("via")
                .unwrap_or("")
                .split_whitespace()
                .map(str::to_string)
                .collect();
            for e in std::iter::once(from)
                .chain(std::iter::once(to))
                .chain(via.iter().map(String::as_str))
            {
                if self.net.edge(e).is_none() {
                    return Err(err(format!(
                        "`{id}` names the edge `{e}`, which is not in the net"
                    )));
                }
            }
            let edges = routing::route(self.net, from, to, &via).ok_or_else(|| {
                err(format!("no connection between edge `{from}` and edge `{to}` for `{id}` (SUMO quits on such a trip)"))
            })?;
            RouteRef::Edges(Arc::new(edges))
        } else if n.attribute("fromJunction").is_some() || n.attribute("fromTaz").is_some() {
            return Err(err(format!(
                "`{id}` starts at a junction or TAZ; greentime reads routes, edges (from/to/via) only"
            )));
        } else {
            return Err(err(format!(
                "`{id}` has no route: expected `route`, a <route> child, or `from` and `to`"
            )));
        };
        let parse = |name: &'static str| n.attribute(name).map(|v| (name, v));
        let lane = match parse("departLane") {
            None => DepartLane::BestProb,
            Some((a, v)) => DepartLane::parse(v)
                .ok_or_else(|| err(format!("`{id}`: {a}=\"{v}\" is not a SUMO departLane")))?,
        };
        let pos = match parse("departPos") {
            None => DepartPos::Base,
            Some((a, v)) => DepartPos::parse(v)
                .ok_or_else(|| err(format!("`{id}`: {a}=\"{v}\" is not a SUMO departPos")))?,
        };
        let speed = match parse("departSpeed") {
            None => DepartSpeed::Avg,
            Some((a, v)) => DepartSpeed::parse(v)
                .ok_or_else(|| err(format!("`{id}`: {a}=\"{v}\" is not a SUMO departSpeed")))?,
        };
        if matches!(pos, DepartPos::RandomFree | DepartPos::Stop) {
            self.set.unsupported.push(Refusal {
                feature: format!("departPos=\"{pos}\""),
                element: format!("`{id}` at {at}"),
                fix: crate::support::USE_SUMO.into(),
            });
        }
        for a in [
            "arrivalLane",
            "arrivalPos",
            "arrivalSpeed",
            "departPosLat",
            "departEdge",
        ] {
            if let Some(v) = n.attribute(a)
                && !matches!(v, "current" | "max" | "center" | "0")
            {
                self.set.unsupported.push(Refusal {
                    feature: format!("{a}=\"{v}\""),
                    element: format!("`{id}` at {at}"),
                    fix: crate::support::USE_SUMO.into(),
                });
            }
        }
        let speed_factor = match n.attribute("speedFactor") {
            None => None,
            Some(v) => Some(
                v.parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite() && *x > 0.0)
                    .ok_or_else(|| {
                        err(format!(
                            "`{id}`: speedFactor=\"{v}\" is not a positive factor"
                        ))
                    })?,
            ),
        };
        Ok(Common {
            id,
            vtype,
            route,
            lane,
            pos,
            speed,
            speed_factor,
            origin: at.to_string(),
        })
    }

    /// A flow's timing, with SUMO's rules for which attributes go together.
    fn timing(
        &self,
        n: roxmltree::Node<'_, '_>,
        interval: Option<(u64, u64)>,
        run_begin_ms: u64,
        err: &dyn Fn(String) -> ScenarioError,
    ) -> Result<FlowTiming, ScenarioError> {
        let id = n.attribute("id").unwrap_or("");
        let secs = |name: &str| -> Result<Option<f64>, ScenarioError> {
            n.attribute(name)
                .map(|v| {
                    v.trim()
                        .parse::<f64>()
                        .ok()
                        .filter(|x| x.is_finite() && *x >= 0.0)
                        .ok_or_else(|| {
                            err(format!("flow `{id}`: {name}=\"{v}\" is not a number >= 0"))
                        })
                })
                .transpose()
        };
        // SUMO: a flow without `begin` begins with the run
        let begin_ms = secs("begin")?
            .map(to_ms)
            .or(interval.map(|i| i.0))
            .unwrap_or(run_begin_ms);
        let end_ms = secs("end")?
            .map(to_ms)
            .or(interval.map(|i| i.1).filter(|e| *e != u64::MAX));
        let number = n
            .attribute("number")
            .map(|v| {
                v.trim()
                    .parse::<u64>()
                    .map_err(|_| err(format!("flow `{id}`: number=\"{v}\" is not a count")))
            })
            .transpose()?;
        let period = n.attribute("period");
        let vph = secs("vehsPerHour")?.or(secs("perHour")?);
        let prob = secs("probability")?;
        let given = [period.is_some(), vph.is_some(), prob.is_some()]
            .iter()
            .filter(|x| **x)
            .count();
        if given > 1 {
            return Err(err(format!(
                "flow `{id}` gives more than one of period, vehsPerHour and probability; SUMO allows one"
            )));
        }
        if given == 1 && end_ms.is_some() && number.is_some() && n.attribute("end").is_some() {
            return Err(err(format!(
                "flow `{id}` gives both `end` and `number` with a rate; SUMO allows at most one of them"
            )));
        }
        let repetition = if let Some(p) = period {
            if let Some(rate) = p
                .trim()
                .strip_prefix("exp(")
                .and_then(|r| r.strip_suffix(')'))
            {
                let rate: f64 = rate
                    .trim()
                    .parse()
                    .ok()
                    .filter(|r: &f64| r.is_finite() && *r > 0.0)
                    .ok_or_else(|| {
                        err(format!(
                            "flow `{id}`: period=\"{p}\": expected exp(rate) with a rate > 0"
                        ))
                    })?;
                Repetition::Exp { rate_vps: rate }
            } else {
                let s: f64 = p
                    .trim()
                    .parse()
                    .ok()
                    .filter(|s: &f64| s.is_finite() && *s > 0.0)
                    .ok_or_else(|| err(format!("flow `{id}`: period=\"{p}\" is not a time > 0")))?;
                Repetition::Period {
                    offset_ms: to_ms(s),
                }
            }
        } else if let Some(v) = vph {
            if v <= 0.0 {
                return Err(err(format!("flow `{id}`: vehsPerHour must be > 0")));
            }
            Repetition::Period {
                offset_ms: to_ms(3600.0 / v),
            }
        } else if let Some(p) = prob {
            if !(p > 0.0 && p <= 1.0) {
                return Err(err(format!(
                    "flow `{id}`: probability {p} lies outside (0, 1]"
                )));
            }
            Repetition::Probability(p)
        } else {
            let (Some(n_veh), Some(end)) = (number, end_ms) else {
                return Err(err(format!(
                    "flow `{id}` needs a rate (period, vehsPerHour or probability) or `number` with `end`"
                )));
            };
            // `number` over begin–end: SUMO divides in whole milliseconds (truncating)
            let offset_ms = end
                .saturating_sub(begin_ms)
                .checked_div(n_veh)
                .map_or(u64::MAX / 4, |o| o.max(1));
            Repetition::Period { offset_ms }
        };
        let end_ms = match (end_ms, number, repetition) {
            (Some(e), _, _) => e,
            (None, Some(k), Repetition::Period { offset_ms }) => {
                begin_ms + k.saturating_mul(offset_ms)
            }
            // no end: SUMO takes the run's end, or 24 h after begin
            _ => u64::MAX,
        };
        Ok(FlowTiming {
            begin_ms,
            end_ms,
            number,
            repetition,
        })
    }
}
