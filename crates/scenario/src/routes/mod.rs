//! Demand from SUMO route files, with SUMO 1.28's semantics: `<vType>`,
//! `<vTypeDistribution>`, `<route>`, `<routeDistribution>`, `<vehicle>`, `<trip>` and `<flow>`
//! (`vehsPerHour`, `period`, `period="exp(λ)"`, `probability`, `number`), the departure
//! attributes and SUMO's rules for unsorted files and begin times. A [`RouteSet`] is the files
//! as read; [`RouteSet::realise`] draws one run's vehicles from it (the random flows and
//! distributions from the run's seed), which both simulators then take, so that they see the
//! same vehicles (see `docs/scenario.md`).

pub mod depart;
pub mod flows;
mod read;
mod realise;
pub mod routing;
mod vehicle;
pub mod vtypes;

use std::path::Path;
use std::sync::Arc;

use crate::error::{ScenarioError, read_text};
use crate::net::Net;
use crate::support::Refusal;
use depart::{DepartLane, DepartPos, DepartSpeed};
use flows::FlowTiming;
use vtypes::RouteType;

/// Most vehicles one run may have: a bound on memory whatever the files say, the same as the
/// counts' ([`crate::MAX_VEHICLES_PER_RUN`]; `docs/scenario.md` §3.6).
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

impl RouteSet {
    /// Reads route files (in SUMO's order: as given) against `net`; `begin_s` is the run's
    /// begin (vehicles before it are dropped as SUMO drops them).
    pub fn from_files(paths: &[&Path], net: &Net, begin_s: u32) -> Result<RouteSet, ScenarioError> {
        let mut texts = Vec::new();
        for p in paths {
            let text = read_text(p, "a SUMO route file (.rou.xml)")?;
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
        read::read(files, net, begin_s)
    }

    /// Whether any vehicle or flow is defined.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }
}
