//! The scenario file (TOML): which net, which traffic light, the signal plan and the movements.

use std::path::{Path, PathBuf};

use crate::error::ScenarioError;
use crate::file::{MovementFile, PhaseFile, ScenarioFile};
use crate::net::{LaneId, Net};
use crate::plan::{Phase, SignalPlan, Stage};

/// How far an upstream detector must lie from either end of its lane, m.
pub const MIN_DETECTOR_CLEARANCE_M: f64 = 10.0;

/// A turning movement: vehicles from one edge to another on dedicated lanes.
#[derive(Debug, Clone, PartialEq)]
pub struct Movement {
    /// Name as in the counts file header, e.g. `EBT`.
    pub name: String,
    pub from_edge: String,
    pub to_edge: String,
    /// Lane indices on `from_edge` the movement uses; its count is split evenly over them.
    pub lanes: Vec<usize>,
    /// For each of `lanes`, the lanes driven: incoming, internal, outgoing.
    pub paths: Vec<Vec<LaneId>>,
}

/// A validated scenario.
#[derive(Debug, Clone)]
pub struct Scenario {
    pub name: String,
    pub net: Net,
    /// The network's text, so that SUMO files can be written for an embedded scenario too.
    pub net_xml: String,
    /// Where the net came from (a path, or `<embedded>`).
    pub net_origin: String,
    pub traffic_light: String,
    pub signal: SignalPlan,
    /// The incoming lanes the traffic light controls, in link-index order (the observation order).
    pub controlled_lanes: Vec<LaneId>,
    /// Where each controlled lane's upstream detector (an induction loop) lies, metres from the
    /// lane's start: `detector_gap_s` of travel at the speed limit before the stop line.
    pub detector_pos_m: Vec<f64>,
    /// The lanes the traffic light's links lead to, in order of first link index.
    pub outgoing_lanes: Vec<LaneId>,
    pub movements: Vec<Movement>,
    /// What is legal but probably not meant, one message each naming the file and the
    /// element: greens for links whose paths cross, movements never served, no yellow.
    pub warnings: Vec<String>,
}

/// The default scenario file, embedded.
pub const DEFAULT_SCENARIO_TOML: &str =
    include_str!("../../../scenarios/second-ring-road/scenario.toml");
/// The default network, built by netconvert from the plain XML files next to it.
pub const DEFAULT_NET_XML: &str =
    include_str!("../../../scenarios/second-ring-road/intersection.net.xml");

impl Scenario {
    /// The study's intersection, embedded in the binary.
    pub fn default_scenario() -> Scenario {
        Scenario::from_parts(DEFAULT_SCENARIO_TOML, "<embedded scenario.toml>", |_| {
            Ok((
                DEFAULT_NET_XML.to_string(),
                "<embedded intersection.net.xml>".into(),
            ))
        })
        .expect("the embedded default scenario is valid")
    }

    /// Reads a scenario file; its `net` is resolved relative to the file.
    pub fn from_file(path: &Path) -> Result<Scenario, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError::Io {
            path: path.display().to_string(),
            message: format!("{e}; expected a scenario TOML file"),
        })?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Scenario::from_parts(&text, &path.display().to_string(), |net| {
            let net_path: PathBuf = dir.join(net);
            let xml = std::fs::read_to_string(&net_path).map_err(|e| ScenarioError::Io {
                path: net_path.display().to_string(),
                message: format!(
                    "{e}; expected the SUMO .net.xml named by `net` in {}",
                    path.display()
                ),
            })?;
            Ok((xml, net_path.display().to_string()))
        })
    }

    /// The scenario `scenario init` would write for traffic light `tls` of the net at
    /// `net_path`, built in memory (`--net … --tls …`), with the file it corresponds to.
    pub fn from_net(net_path: &Path, tls: &str) -> Result<(Scenario, ScenarioFile), ScenarioError> {
        Scenario::from_net_with(net_path, tls, &[])
    }

    /// As [`Scenario::from_net`], with the signal programs of SUMO additional files loaded
    /// after the net's (the last program of the traffic light is the one SUMO runs).
    pub fn from_net_with(
        net_path: &Path,
        tls: &str,
        additional: &[PathBuf],
    ) -> Result<(Scenario, ScenarioFile), ScenarioError> {
        let origin = net_path.display().to_string();
        let xml = std::fs::read_to_string(net_path).map_err(|e| ScenarioError::Io {
            path: origin.clone(),
            message: format!("{e}; expected a SUMO .net.xml file (--net)"),
        })?;
        let mut net = Net::parse(&xml, &origin)?;
        for add in additional {
            net.programs.extend(crate::tls::programs_from_file(add)?);
        }
        let file = crate::init::scenario_from_net(&net, &origin, &origin, tls)?;
        let scenario = Scenario::build(
            &file,
            &format!("{origin} (--tls {tls})"),
            net,
            xml,
            origin.clone(),
        )?;
        Ok((scenario, file))
    }

    /// Parses and validates a scenario; `load_net` turns the `net` field into (text, origin).
    pub fn from_parts(
        text: &str,
        origin: &str,
        load_net: impl FnOnce(&str) -> Result<(String, String), ScenarioError>,
    ) -> Result<Scenario, ScenarioError> {
        let file: ScenarioFile = toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].lines().count().max(1));
            ScenarioError::Net {
                path: origin.to_string(),
                line,
                message: format!("invalid scenario file: {}", e.message()),
            }
        })?;
        let (net_xml, net_origin) = load_net(&file.net)?;
        let net = Net::parse(&net_xml, &net_origin)?;
        Scenario::build(&file, origin, net, net_xml, net_origin)
    }

    /// Validates a scenario file against its parsed net; `origin` names the file in errors.
    pub fn build(
        file: &ScenarioFile,
        origin: &str,
        net: Net,
        net_xml: String,
        net_origin: String,
    ) -> Result<Scenario, ScenarioError> {
        let field_err = |field: &str, message: String| ScenarioError::Scenario {
            path: origin.to_string(),
            field: field.to_string(),
            message,
        };

        let n_links = net
            .traffic_lights
            .iter()
            .find(|(id, _)| *id == file.traffic_light)
            .map(|(_, n)| *n)
            .ok_or_else(|| {
                let known: Vec<&str> = net
                    .traffic_lights
                    .iter()
                    .map(|(id, _)| id.as_str())
                    .collect();
                let has = if known.is_empty() {
                    "it has none (no <tlLogic>, no connection with a `tl`); expected a net built by netconvert with the junction as a traffic light".to_string()
                } else {
                    format!("it has: {}", known.join(", "))
                };
                field_err(
                    "traffic_light",
                    format!(
                        "`{}` is not a traffic light of {net_origin}; {has}",
                        file.traffic_light
                    ),
                )
            })?;

        for (field, v) in [
            ("yellow_s", file.yellow_s),
            ("max_green_s", file.max_green_s),
        ] {
            if v > 3600 {
                return Err(field_err(
                    field,
                    format!(
                        "{v} s is more than an hour; expected seconds such as 3 (yellow) or 60 (green)"
                    ),
                ));
            }
        }
        if file.min_green_s == 0 {
            return Err(field_err("min_green_s", "must be at least 1 s".into()));
        }
        if file.min_green_s > file.max_green_s {
            return Err(field_err(
                "min_green_s",
                format!(
                    "min_green_s = {} exceeds max_green_s = {}; expected min_green_s <= max_green_s",
                    file.min_green_s, file.max_green_s
                ),
            ));
        }
        if !(file.min_green_s..=file.max_green_s).contains(&file.fixed_green_s) {
            return Err(field_err(
                "fixed_green_s",
                format!(
                    "{} s lies outside [min_green_s, max_green_s] = [{}, {}]",
                    file.fixed_green_s, file.min_green_s, file.max_green_s
                ),
            ));
        }
        if file.phases.is_empty() {
            return Err(field_err(
                "phases",
                "expected at least one [[phases]] entry".into(),
            ));
        }

        // controlled incoming lanes in link-index order
        let mut links: Vec<(usize, LaneId, LaneId)> = net
            .connections
            .iter()
            .filter_map(|c| match &c.tl {
                Some((tl, ix)) if *tl == file.traffic_light => Some((*ix, c.from, c.to)),
                _ => None,
            })
            .collect();
        links.sort();
        let mut controlled_lanes: Vec<LaneId> = Vec::new();
        let mut outgoing_lanes: Vec<LaneId> = Vec::new();
        for &(_, from, to) in &links {
            if !controlled_lanes.contains(&from) {
                controlled_lanes.push(from);
            }
            if !outgoing_lanes.contains(&to) {
                outgoing_lanes.push(to);
            }
        }
        if !(file.detector_gap_s.is_finite() && file.detector_gap_s >= 0.0) {
            return Err(field_err(
                "detector_gap_s",
                format!(
                    "{} is not a travel time; expected seconds >= 0 (SUMO's default is 2)",
                    file.detector_gap_s
                ),
            ));
        }
        let mut detector_pos_m = Vec::new();
        for &l in &controlled_lanes {
            let lane = &net.lanes[l];
            let from_stop_m = file.detector_gap_s * lane.speed_mps;
            // the engine's loops see the vehicles whose front is on the lane: a vehicle must be
            // past the loop before it reaches the stop line, and enter the lane before it
            if from_stop_m < MIN_DETECTOR_CLEARANCE_M
                || lane.length_m - from_stop_m < MIN_DETECTOR_CLEARANCE_M
            {
                return Err(field_err(
                    "detector_gap_s",
                    format!(
                        "{} s of travel at {} m/s puts the detector of lane `{}` {from_stop_m:.1} m before its stop line, on a {:.1} m lane; expected it at least {MIN_DETECTOR_CLEARANCE_M} m from both ends of the lane",
                        file.detector_gap_s, lane.speed_mps, lane.id, lane.length_m
                    ),
                ));
            }
            detector_pos_m.push(lane.length_m - from_stop_m);
        }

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
            let transition =
                transition_of(file, p).map_err(|(key, m)| field_err(&field(key), m))?;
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
            for &(ix, from, to) in &links {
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

        let derived;
        let movement_files = if file.movements.is_empty() {
            derived = derive_movements(&net, &links);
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

        let mut warnings = Vec::new();
        let link_name = |ix: usize| {
            links
                .iter()
                .find(|(i, _, _)| *i == ix)
                .map(|&(_, from, to)| {
                    format!("{ix} ({} → {})", net.lanes[from].id, net.lanes[to].edge)
                })
                .unwrap_or_else(|| ix.to_string())
        };
        let green = |state: &str, ix: usize| matches!(state.as_bytes().get(ix), Some(b'G' | b'g'));
        for (i, p) in phases.iter().enumerate() {
            let crossing: Vec<String> = net
                .link_foes
                .iter()
                .filter(|(tl, a, b)| {
                    // a permissive green that yields to the other is SUMO's way of serving
                    // both, not a crossing
                    let yields = |x: usize, y: usize| {
                        p.green.as_bytes().get(x) == Some(&b'g')
                            && net.tl_link_conflicts(tl, x).1.contains(&y)
                    };
                    *tl == file.traffic_light
                        && green(&p.green, *a)
                        && green(&p.green, *b)
                        && !yields(*a, *b)
                        && !yields(*b, *a)
                })
                .map(|&(_, a, b)| format!("{} and {}", link_name(a), link_name(b)))
                .collect();
            if !crossing.is_empty() {
                let more = crossing.len().saturating_sub(4);
                let mut listed = crossing[..crossing.len().min(4)].join(", ");
                if more > 0 {
                    listed += &format!(" and {more} more pairs");
                }
                warnings.push(format!(
                    "{origin}: phases[{i}] `{}` gives green to links whose paths cross (foes in the junction's <request> rows of {net_origin}): {}; the simulated vehicles may drive through each other; serve them in separate phases",
                    p.name,
                    listed
                ));
            }
        }
        for m in &movements {
            let unserved: Vec<String> = m
                .paths
                .iter()
                .filter_map(|path| net.link_index(path[0], &m.to_edge, &file.traffic_light))
                .filter(|&ix| !phases.iter().any(|p| green(&p.green, ix)))
                .map(link_name)
                .collect();
            if !unserved.is_empty() {
                warnings.push(format!(
                    "{origin}: movements.{} never gets a green: no phase has `G` or `g` for link {}; its vehicles will only queue",
                    m.name,
                    unserved.join(", link ")
                ));
            }
        }
        if file.yellow_s == 0 {
            warnings.push(format!(
                "{origin}: field `yellow_s`: 0 s: every green turns red at once, with no yellow; expected the usual 3 to 5 s"
            ));
        }

        Ok(Scenario {
            name: file.name.clone(),
            net,
            net_xml,
            net_origin,
            traffic_light: file.traffic_light.clone(),
            signal: SignalPlan {
                phases,
                fixed_green_s: file.fixed_green_s,
                offset_s: file.offset_s,
            },
            controlled_lanes,
            detector_pos_m,
            outgoing_lanes,
            movements,
            warnings,
        })
    }

    /// SUMO ids of the controlled lanes, in observation order.
    pub fn controlled_lane_ids(&self) -> Vec<&str> {
        self.controlled_lanes
            .iter()
            .map(|&l| self.net.lanes[l].id.as_str())
            .collect()
    }

    /// SUMO ids of the outgoing lanes, in [`Scenario::outgoing_lanes`] order.
    pub fn outgoing_lane_ids(&self) -> Vec<&str> {
        self.outgoing_lanes
            .iter()
            .map(|&l| self.net.lanes[l].id.as_str())
            .collect()
    }

    /// A short fingerprint of the scenario (FNV-1a of its parts), for manifests.
    pub fn fingerprint(&self) -> String {
        let mut h = crate::Fnv::default();
        h.write(self.net_xml.as_bytes());
        h.write(self.traffic_light.as_bytes());
        let phases = &self.signal.phases;
        for p in phases {
            h.write(p.green.as_bytes());
            h.write(p.yellow().as_bytes());
        }
        for m in &self.movements {
            h.write(m.name.as_bytes());
            h.write(format!("{:?}", m.paths).as_bytes());
        }
        // the study's plan (one yellow, shared bounds) hashes as it always has, so that the
        // fingerprints recorded with trained policies stay valid
        let first = &phases[0];
        let yellow_s = first.transition.first().map_or(0, |s| s.duration_s);
        h.write(
            format!(
                "{} {} {} {}",
                yellow_s, first.min_green_s, first.max_green_s, self.signal.fixed_green_s
            )
            .as_bytes(),
        );
        let uniform = self.signal.offset_s == 0
            && phases.iter().all(|p| {
                p.transition.len() == 1
                    && p.transition[0].duration_s == yellow_s
                    && (p.min_green_s, p.max_green_s) == (first.min_green_s, first.max_green_s)
                    && p.program_green_s == self.signal.fixed_green_s
            });
        if !uniform {
            for p in phases {
                h.write(
                    format!(
                        "{:?} {} {} {}",
                        p.transition, p.min_green_s, p.max_green_s, p.program_green_s
                    )
                    .as_bytes(),
                );
            }
            h.write(self.signal.offset_s.to_string().as_bytes());
        }
        format!("{:016x}", h.finish())
    }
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

/// One movement per (incoming edge, outgoing edge) pair of the traffic light's links, named
/// `from-to`, on every lane of the incoming edge that has such a link.
pub(crate) fn derive_movements(
    net: &Net,
    links: &[(usize, LaneId, LaneId)],
) -> std::collections::BTreeMap<String, MovementFile> {
    let mut out: std::collections::BTreeMap<String, MovementFile> = Default::default();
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
