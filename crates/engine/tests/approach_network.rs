//! Approach networks (issue 13): routes over several edges and an unsignalised priority
//! junction before the controlled light. A minor road joins the major road at junction `P`
//! 200 m upstream of traffic light `C`; its vehicles slow down to look for the major stream,
//! wait at the stop line and merge in its gaps (SUMO's `m` links: `MSLink::opened`,
//! `blockedByFoe`, `computeFoeArrivalTimeBraking`), then both streams cross the light. Native
//! engine vs `sumo`, dawdling and speed spread off: every vehicle-step of SUMO's
//! `--fcd-output` must match to 1e-6.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use greentime_engine::{Departures, Engine, EngineConfig};
use greentime_scenario::Scenario;
use greentime_scenario::routes::RouteSet;
use greentime_sumo::{SignalProgram, find_sumo, read_fcd, realisation_xml};

const END_S: u32 = 600;

fn fixture(f: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/fixtures/priority-approach")
        .join(f)
}

#[test]
fn a_minor_road_merges_at_a_priority_junction_as_in_sumo() {
    let sumo = find_sumo(None).unwrap_or_else(|e| panic!("this test needs SUMO: {e}"));
    let (s, _) = Scenario::from_net(&fixture("net.net.xml"), "C").unwrap();
    let set = RouteSet::from_files(&[&fixture("demand.rou.xml")], &s.net, 0).unwrap();
    let real = set.realise(&s.net, 0, 0, END_S).unwrap();
    let refusals = greentime_scenario::support::demand_refusals(&s, &set, &real);
    assert!(refusals.is_empty(), "{refusals:?}");
    let refusals = greentime_scenario::support::signal_refusals(&s);
    assert!(refusals.is_empty(), "{refusals:?}");

    let dir = tempfile::tempdir().unwrap();
    let routes = dir.path().join("routes.rou.xml");
    std::fs::write(&routes, realisation_xml(&real)).unwrap();
    let fcd_path = dir.path().join("fcd.xml");
    let out = Command::new(&sumo)
        .arg("-n")
        .arg(fixture("net.net.xml"))
        .arg("-r")
        .arg(&routes)
        .args(["--end", &END_S.to_string()])
        .arg("--fcd-output")
        .arg(&fcd_path)
        .args(["--precision", "10", "--no-step-log", "true"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let sumo_rows = common::sumo_rows(read_fcd(&fcd_path).unwrap());

    let program = SignalProgram::program(&s.signal);
    let state_at = |t: u32| program.state_at(t);
    let mut engine = Engine::new(
        &s,
        Departures::Routes(real.clone()),
        EngineConfig::default(),
    );
    let native_rows = common::native_rows(&s, &mut engine, 0, END_S, state_at);
    common::print_debug_vehicles(&sumo_rows, &native_rows, 0, END_S, state_at, |id| {
        let d = real.departures.iter().find(|d| d.id == id);
        format!("{:?}", d.map(|d| (d.depart_ms, d.lane, d.pos, d.speed)))
    });

    // the situations the test claims, in SUMO's own trajectories: minor-road vehicles standing
    // at P's stop line while a major-road vehicle passes the junction, minor-road vehicles
    // merging, and routes over three edges and two junctions
    let on = |t: u32, lane: &str| {
        sumo_rows
            .iter()
            .any(|((tt, _), (l, _, _))| *tt == t && l == lane)
    };
    let yielded = sumo_rows
        .iter()
        .filter(|((t, id), (lane, pos, v))| {
            id.starts_with("mn.") && lane == "M2P_0" && *pos > 191.0 && *v < 0.1 && on(*t, ":P_1_0")
        })
        .count();
    assert!(
        yielded >= 10,
        "minor vehicles waiting while the major stream passes: {yielded} vehicle-steps"
    );
    let merged = sumo_rows
        .iter()
        .filter(|((_, id), (lane, _, _))| id.starts_with("mn.") && lane == ":P_0_0")
        .map(|((_, id), _)| id.clone())
        .collect::<std::collections::HashSet<_>>()
        .len();
    assert!(merged >= 10, "minor vehicles that merged: {merged}");
    let crossed_both = sumo_rows
        .iter()
        .filter(|((_, id), (lane, _, _))| id.starts_with("wm.") && lane == "C2E_0")
        .map(|((_, id), _)| id.clone())
        .collect::<std::collections::HashSet<_>>()
        .len();
    assert!(
        crossed_both >= 20,
        "major vehicles through both junctions: {crossed_both}"
    );
    common::assert_rows_match(&sumo_rows, &native_rows, END_S);
}
