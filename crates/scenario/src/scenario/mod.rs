//! The scenario file (TOML): which net, which traffic light, the signal plan and the movements,
//! validated against the net into a [`Scenario`]. The phases, the movements and the warnings
//! each have their own module.

mod movements;
mod phases;
mod warnings;

use std::path::{Path, PathBuf};

use crate::error::{ScenarioError, read_text};
use crate::file::ScenarioFile;
use crate::net::{LaneId, Net};
use crate::plan::SignalPlan;
pub(crate) use movements::derive_movements;

/// A traffic-light link: (link index, incoming lane, outgoing lane).
type Link = (usize, LaneId, LaneId);

/// Builds the error of a scenario-file field from its name and the message.
type FieldErr<'a> = &'a dyn Fn(&str, String) -> ScenarioError;

/// How far an upstream detector must lie from either end of its lane, m.
pub const MIN_DETECTOR_CLEARANCE_M: f64 = 10.0;

/// A turning movement: vehicles from one edge to another on dedicated lanes.
#[derive(Debug, Clone, PartialEq)]
pub struct Movement {
    /// Name as in the counts file header, e.g. `EBT`.
    pub name: String,
    /// The edge the movement comes from.
    pub from_edge: String,
    /// The edge it goes to.
    pub to_edge: String,
    /// Lane indices on `from_edge` the movement uses; its count is split evenly over them.
    pub lanes: Vec<usize>,
    /// For each of `lanes`, the lanes driven: incoming, internal, outgoing.
    pub paths: Vec<Vec<LaneId>>,
}

/// A validated scenario.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The scenario's name (`name` in the file).
    pub name: String,
    /// The network.
    pub net: Net,
    /// The network's text, so that SUMO files can be written for an embedded scenario too.
    pub net_xml: String,
    /// Where the net came from (a path, or `<embedded>`).
    pub net_origin: String,
    /// The id of the traffic light controlled.
    pub traffic_light: String,
    /// Its signal plan: the phases, their bounds and transitions, the program.
    pub signal: SignalPlan,
    /// The incoming lanes the traffic light controls, in link-index order (the observation order).
    pub controlled_lanes: Vec<LaneId>,
    /// Where each controlled lane's upstream detector (an induction loop) lies, metres from the
    /// lane's start: `detector_gap_s` of travel at the speed limit before the stop line.
    pub detector_pos_m: Vec<f64>,
    /// The lanes the traffic light's links lead to, in order of first link index.
    pub outgoing_lanes: Vec<LaneId>,
    /// The turning movements the demand is counted by.
    pub movements: Vec<Movement>,
    /// What is legal but probably not meant, one message each naming the file and the
    /// element: greens for links whose paths cross, movements never served, no yellow.
    pub warnings: Vec<String>,
}

/// The default scenario file, embedded.
pub const DEFAULT_SCENARIO_TOML: &str =
    include_str!("../../../../scenarios/second-ring-road/scenario.toml");
/// The default network, built by netconvert from the plain XML files next to it.
pub const DEFAULT_NET_XML: &str =
    include_str!("../../../../scenarios/second-ring-road/intersection.net.xml");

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
        let text = read_text(path, "a scenario TOML file")?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Scenario::from_parts(&text, &path.display().to_string(), |net| {
            let net_path: PathBuf = dir.join(net);
            let xml = read_text(
                &net_path,
                format!("the SUMO .net.xml named by `net` in {}", path.display()),
            )?;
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
        let xml = read_text(net_path, "a SUMO .net.xml file (--net)")?;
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
        let mut links: Vec<Link> = net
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

        let phases = phases::phases(
            file,
            n_links,
            &links,
            &controlled_lanes,
            &outgoing_lanes,
            &field_err,
        )?;
        let movements = movements::movements(file, &net, &links, &net_origin, &field_err)?;
        let warnings =
            warnings::warnings(file, origin, &net, &net_origin, &links, &phases, &movements);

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
