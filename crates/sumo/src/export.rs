//! A self-contained SUMO scenario (net, routes, signal program, `.sumocfg`) from the same
//! demand the native engine draws from, so that both simulators do the same thing.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use greentime_scenario::routes::{DEFAULT_VTYPE, Realisation};
use greentime_scenario::{Arrival, Demand, Phase, Scenario, SignalPlan, VehicleType};

use crate::locate::SumoError;

/// A static signal program: (state, duration) pairs run in a loop from t = 0.
#[derive(Debug, Clone, PartialEq)]
pub struct SignalProgram {
    /// The states and their durations, s.
    pub phases: Vec<(String, u32)>,
    /// SUMO's `offset`: the cycle starts at this time (and every cycle before and after).
    pub offset_s: i64,
}

impl SignalProgram {
    /// The fixed-time plan: every green `green_s`, each followed by its transition.
    pub fn fixed_time(plan: &SignalPlan, green_s: u32) -> SignalProgram {
        Self::with_greens(plan, |p| green_s.clamp(p.min_green_s, p.max_green_s))
    }

    /// The plan's own program: each phase's program green, then its transition, from its
    /// offset.
    pub fn program(plan: &SignalPlan) -> SignalProgram {
        SignalProgram {
            offset_s: plan.offset_s,
            ..Self::with_greens(plan, |p| p.program_green_s)
        }
    }

    fn with_greens(plan: &SignalPlan, green_s: impl Fn(&Phase) -> u32) -> SignalProgram {
        let mut phases = Vec::new();
        for p in &plan.phases {
            phases.push((p.green.clone(), green_s(p)));
            for stage in &p.transition {
                phases.push((stage.state.clone(), stage.duration_s));
            }
        }
        SignalProgram {
            phases,
            offset_s: 0,
        }
    }

    /// Cycle length, s.
    pub fn cycle_s(&self) -> u32 {
        self.phases.iter().map(|(_, d)| d).sum()
    }

    /// The state in force during the step at `time_s` (the cycle starts at the offset).
    pub fn state_at(&self, time_s: u32) -> &str {
        let cycle = i64::from(self.cycle_s().max(1));
        let mut t = (i64::from(time_s) - self.offset_s).rem_euclid(cycle) as u32;
        for (state, d) in &self.phases {
            if t < *d {
                return state;
            }
            t -= d;
        }
        &self.phases[0].0
    }
}

/// One vehicle with a fixed departure (for replays and tests).
#[derive(Debug, Clone, PartialEq)]
pub struct RouteVehicle {
    /// The vehicle's id.
    pub id: String,
    /// Its departure time, s.
    pub depart_s: u32,
    /// The edge it starts on.
    pub from_edge: String,
    /// The edge it leaves the network by.
    pub to_edge: String,
    /// The lane index it departs on.
    pub depart_lane: usize,
}

/// What the route file holds.
#[derive(Debug, Clone, Copy)]
pub enum Routes<'a> {
    /// Poisson flows, one per (movement, lane) and interval: `period="exp(rate)"`.
    Demand(&'a Demand),
    /// Individual vehicles.
    Vehicles(&'a [RouteVehicle]),
    /// A realisation of the demand's arrival process (the one the native engine draws for the
    /// same seed): one `<vehicle>` per arrival.
    Arrivals(&'a Demand, &'a [Arrival]),
    /// One run's vehicles of route files (their types as written, their routes and
    /// departure attributes; random flows and distributions already drawn).
    Realisation(&'a Realisation),
}

/// Text escaped for an XML attribute value.
pub fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

/// The route file of a realisation: each type used, as written (less `probability`), and one
/// `<vehicle>` per departure with its route and departure attributes. Departures are written at
/// the step they are due, in the realisation's order: SUMO inserts vehicles due in one step in
/// file order, and flows' vehicles in the order of the flows, whatever their times within the
/// step (and it drops a vehicle listed after a later one).
pub fn realisation_xml(real: &Realisation) -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<!-- written by greentime: one run of route files -->\n<routes>\n",
    );
    let mut used = vec![false; real.types.len()];
    for d in &real.departures {
        used[d.vtype] = true;
    }
    // SUMO's default type is written only where the files redefine it
    let written = |t: &&greentime_scenario::routes::vtypes::RouteType| {
        t.id != DEFAULT_VTYPE || !t.attributes.is_empty()
    };
    for (t, _) in real
        .types
        .iter()
        .zip(&used)
        .filter(|(t, u)| **u && written(t))
    {
        s += "    <vType";
        for (k, v) in t.attributes.iter().filter(|(k, _)| k != "probability") {
            let _ = write!(s, " {k}=\"{}\"", xml_escape(v));
        }
        if t.params_xml.is_empty() {
            s += "/>\n";
        } else {
            s += ">\n";
            for (k, v) in &t.params_xml {
                let _ = writeln!(
                    s,
                    "        <param key=\"{}\" value=\"{}\"/>",
                    xml_escape(k),
                    xml_escape(v)
                );
            }
            s += "    </vType>\n";
        }
    }
    for d in &real.departures {
        let _ = write!(
            s,
            "    <vehicle id=\"{}\" type=\"{}\" depart=\"{}\" departLane=\"{}\" departPos=\"{}\" departSpeed=\"{}\"",
            xml_escape(&d.id),
            xml_escape(&real.types[d.vtype].id),
            d.depart_step_s(),
            d.lane,
            d.pos,
            d.speed
        );
        if let Some(f) = d.speed_factor {
            let _ = write!(s, " speedFactor=\"{f}\"");
        }
        let edges: Vec<String> = d.edges.iter().map(|e| xml_escape(e)).collect();
        let _ = writeln!(s, "><route edges=\"{}\"/></vehicle>", edges.join(" "));
    }
    s += "</routes>\n";
    s
}

/// Paths of an exported scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct ExportedScenario {
    /// The folder holding every file.
    pub dir: PathBuf,
    /// The network (`net.net.xml`).
    pub net: PathBuf,
    /// The route file (`routes.rou.xml`).
    pub routes: PathBuf,
    /// The static signal program (`signal.add.xml`), when one was given.
    pub signal: Option<PathBuf>,
    /// Induction loops at the scenario's upstream detector positions (not in the `.sumocfg`:
    /// add it with `-a` where a controller needs them, as the TraCI backend does).
    pub detectors: PathBuf,
    /// The `.sumocfg` tying net, routes and program together.
    pub config: PathBuf,
}

/// The vehicle type element: every parameter explicit, lane changing off (both simulators keep
/// vehicles on their lane, as `docs/engine.md` says under "What the native engine reproduces";
/// `lc*="0"` turns off the gains of SUMO's LC2013 model, `MSLCM_LC2013`).
pub fn vtype_xml(id: &str, t: &VehicleType) -> String {
    let speed_factor = if t.speed_dev > 0.0 {
        format!("speedFactor=\"normc(1,{},0.2,2)\"", t.speed_dev)
    } else {
        // `speedFactor="1"` alone keeps SUMO's default deviation of 0.1
        "speedFactor=\"1\" speedDev=\"0\"".to_string()
    };
    let id = xml_escape(id);
    format!(
        r#"    <vType id="{id}" vClass="passenger" length="{}" minGap="{}" accel="{}" decel="{}" emergencyDecel="{}" apparentDecel="{}" sigma="{}" tau="{}" maxSpeed="{}" {speed_factor} carFollowModel="Krauss" emissionClass="HBEFA4/PC_petrol_Euro-4" lcSpeedGain="0" lcKeepRight="0" lcCooperative="0"/>
"#,
        t.length_m,
        t.min_gap_m,
        t.accel_mps2,
        t.decel_mps2,
        t.emergency_decel_mps2,
        t.apparent_decel_mps2,
        t.sigma,
        t.tau_s,
        t.max_speed_mps
    )
}

/// The route file's text.
pub fn routes_xml(scenario: &Scenario, routes: Routes<'_>, t: &VehicleType) -> String {
    if let Routes::Realisation(real) = routes {
        return realisation_xml(real);
    }
    let mut s = String::from(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<!-- written by greentime -->\n<routes>\n",
    );
    s += &vtype_xml("greentime", t);
    for m in &scenario.movements {
        let _ = writeln!(
            s,
            "    <route id=\"{}\" edges=\"{} {}\"/>",
            xml_escape(&m.name),
            xml_escape(&m.from_edge),
            xml_escape(&m.to_edge)
        );
    }
    match routes {
        Routes::Demand(demand) => {
            for (iv_ix, iv) in demand.intervals.iter().enumerate() {
                for (f, flow) in demand.flows.iter().enumerate() {
                    let rate = iv.rate_vps[f];
                    if rate <= 0.0 {
                        continue;
                    }
                    let name = xml_escape(&scenario.movements[flow.movement].name);
                    let _ = writeln!(
                        s,
                        "    <flow id=\"{name}_{}_{iv_ix}\" type=\"greentime\" route=\"{name}\" begin=\"{}\" end=\"{}\" period=\"exp({rate})\" departLane=\"{}\" departSpeed=\"max\" departPos=\"base\"/>",
                        flow.depart_lane, iv.start_s, iv.end_s, flow.depart_lane
                    );
                }
            }
        }
        Routes::Arrivals(demand, arrivals) => {
            for (n, a) in arrivals.iter().enumerate() {
                let flow = &demand.flows[a.flow];
                let name = xml_escape(&scenario.movements[flow.movement].name);
                let _ = writeln!(
                    s,
                    "    <vehicle id=\"{name}_{}.{n}\" type=\"greentime\" route=\"{name}\" depart=\"{}\" departLane=\"{}\" departSpeed=\"max\" departPos=\"base\"/>",
                    flow.depart_lane, a.time_s, flow.depart_lane
                );
            }
        }
        Routes::Realisation(_) => unreachable!("written above"),
        Routes::Vehicles(list) => {
            let mut sorted: Vec<&RouteVehicle> = list.iter().collect();
            sorted.sort_by_key(|v| v.depart_s);
            for v in sorted {
                let _ = writeln!(
                    s,
                    "    <vehicle id=\"{}\" type=\"greentime\" depart=\"{}\" departLane=\"{}\" departSpeed=\"max\" departPos=\"base\"><route edges=\"{} {}\"/></vehicle>",
                    xml_escape(&v.id),
                    v.depart_s,
                    v.depart_lane,
                    xml_escape(&v.from_edge),
                    xml_escape(&v.to_edge)
                );
            }
        }
    }
    s += "</routes>\n";
    s
}

/// The additional file with a static program for the scenario's traffic light.
pub fn signal_xml(scenario: &Scenario, program: &SignalProgram) -> String {
    let mut s = format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<additional>\n    <tlLogic id=\"{}\" type=\"static\" programID=\"greentime\" offset=\"{}\">\n",
        xml_escape(&scenario.traffic_light),
        program.offset_s
    );
    for (state, d) in &program.phases {
        let _ = writeln!(
            s,
            "        <phase duration=\"{d}\" state=\"{}\"/>",
            xml_escape(state)
        );
    }
    s += "    </tlLogic>\n</additional>\n";
    s
}

/// The prefix of the induction loops' ids: `det_` + lane id.
pub const DETECTOR_PREFIX: &str = "det_";

/// The additional file with one induction loop per controlled lane at the scenario's upstream
/// detector position; they write nothing (greentime reads them over TraCI).
pub fn detectors_xml(scenario: &Scenario) -> String {
    let mut s = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<additional>\n");
    for (lane, pos_m) in scenario
        .controlled_lane_ids()
        .into_iter()
        .zip(&scenario.detector_pos_m)
    {
        let lane = xml_escape(lane);
        let _ = writeln!(
            s,
            "    <inductionLoop id=\"{DETECTOR_PREFIX}{lane}\" lane=\"{lane}\" pos=\"{pos_m}\" period=\"86400\" file=\"NUL\"/>"
        );
    }
    s += "</additional>\n";
    s
}

/// Writes every `(path, text)` under a temporary name first, then renames them into place: a
/// failure (a full disk) leaves no half-written scenario behind.
fn write_all(files: &[(&Path, &str)]) -> Result<(), SumoError> {
    let io = |path: &Path, e| SumoError::io(format!("{}: cannot write", path.display()), e);
    let mut staged: Vec<(PathBuf, &Path)> = Vec::new();
    for &(path, text) in files {
        let name = path.file_name().unwrap_or_default().to_string_lossy();
        let tmp = path.with_file_name(format!(".{name}.tmp-{}", std::process::id()));
        if let Err(e) = std::fs::write(&tmp, text) {
            let _ = std::fs::remove_file(&tmp);
            for (t, _) in &staged {
                let _ = std::fs::remove_file(t);
            }
            return Err(io(path, e));
        }
        staged.push((tmp, path));
    }
    for (tmp, path) in &staged {
        std::fs::rename(tmp, path).map_err(|e| io(path, e))?;
    }
    Ok(())
}

/// Writes net, routes, the signal program (if any) and a `.sumocfg` running to `end_s` into `dir`.
pub fn export_scenario(
    dir: &Path,
    scenario: &Scenario,
    routes: Routes<'_>,
    vtype: &VehicleType,
    program: Option<&SignalProgram>,
    end_s: u32,
) -> Result<ExportedScenario, SumoError> {
    export_scenario_span(dir, scenario, routes, vtype, program, 0, end_s)
}

/// As [`export_scenario`], for a run over [`begin_s`, `end_s`).
pub fn export_scenario_span(
    dir: &Path,
    scenario: &Scenario,
    routes: Routes<'_>,
    vtype: &VehicleType,
    program: Option<&SignalProgram>,
    begin_s: u32,
    end_s: u32,
) -> Result<ExportedScenario, SumoError> {
    std::fs::create_dir_all(dir)
        .map_err(|e| SumoError::io(format!("{}: cannot create the directory", dir.display()), e))?;
    let net = dir.join("net.net.xml");
    let routes_path = dir.join("routes.rou.xml");
    let routes_text = routes_xml(scenario, routes, vtype);
    let signal = program.map(|p| (dir.join("signal.add.xml"), signal_xml(scenario, p)));
    let detectors = dir.join("detectors.add.xml");
    let detectors_text = detectors_xml(scenario);
    let config = dir.join("scenario.sumocfg");
    let additional = if signal.is_some() {
        "        <additional-files value=\"signal.add.xml\"/>\n"
    } else {
        ""
    };
    let config_text = format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<configuration>\n    <input>\n        <net-file value=\"net.net.xml\"/>\n        <route-files value=\"routes.rou.xml\"/>\n{additional}    </input>\n    <time>\n        <begin value=\"{begin_s}\"/>\n        <end value=\"{end_s}\"/>\n        <step-length value=\"1\"/>\n    </time>\n</configuration>\n"
    );
    let mut files: Vec<(&Path, &str)> = vec![
        (&net, &scenario.net_xml),
        (&routes_path, &routes_text),
        (&detectors, &detectors_text),
        (&config, &config_text),
    ];
    if let Some((path, text)) = &signal {
        files.push((path, text));
    }
    write_all(&files)?;
    let signal = signal.map(|(p, _)| p);
    Ok(ExportedScenario {
        dir: dir.to_path_buf(),
        net,
        routes: routes_path,
        signal,
        detectors,
        config,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const AWKWARD: &str = "a&b<c\"d'e>f";

    fn parse_attr(xml: &str, tag: &str, attr: &str) -> Vec<String> {
        let doc = roxmltree::Document::parse(xml).unwrap_or_else(|e| panic!("{e}:\n{xml}"));
        doc.descendants()
            .filter(|n| n.has_tag_name(tag))
            .filter_map(|n| n.attribute(attr).map(str::to_string))
            .collect()
    }

    #[test]
    fn ids_with_markup_characters_round_trip_through_the_written_xml() {
        let mut s = Scenario::default_scenario();
        s.traffic_light = AWKWARD.to_string();
        let vehicles = [RouteVehicle {
            id: AWKWARD.to_string(),
            depart_s: 0,
            from_edge: format!("{AWKWARD}1"),
            to_edge: format!("{AWKWARD}2"),
            depart_lane: 0,
        }];
        let routes = routes_xml(&s, Routes::Vehicles(&vehicles), &VehicleType::default());
        assert_eq!(parse_attr(&routes, "vehicle", "id"), [AWKWARD]);
        assert_eq!(
            parse_attr(&routes, "route", "edges").last().unwrap(),
            &format!("{AWKWARD}1 {AWKWARD}2")
        );
        let vtype = format!(
            "<routes>{}</routes>",
            vtype_xml(AWKWARD, &VehicleType::default())
        );
        assert_eq!(parse_attr(&vtype, "vType", "id"), [AWKWARD]);
        let program = SignalProgram::fixed_time(&s.signal, 30);
        let signal = signal_xml(&s, &program);
        assert_eq!(parse_attr(&signal, "tlLogic", "id"), [AWKWARD]);
    }

    #[test]
    fn a_failed_write_keeps_the_io_error_as_its_source() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("f");
        std::fs::write(&file, "").unwrap();
        let under_a_file = file.join("scenario");
        let s = Scenario::default_scenario();
        let e = export_scenario(
            &under_a_file,
            &s,
            Routes::Vehicles(&[]),
            &VehicleType::default(),
            None,
            10,
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            format!("{}: cannot create the directory", under_a_file.display())
        );
        let io = std::error::Error::source(&e)
            .and_then(|s| s.downcast_ref::<std::io::Error>())
            .expect("the I/O error is the source");
        // said once along the chain, as the command line prints it
        assert_eq!(greentime_simulator::with_sources(&e), format!("{e}: {io}"));
    }
}
