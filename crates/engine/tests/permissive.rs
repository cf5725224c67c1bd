//! Permissive left turns (`g` links that yield to the oncoming `G` through traffic) on the
//! native engine and on `sumo` (the net's own program, with a protected left phase after each
//! permissive one), dawdling and speed spread off: the left turners slow down to look for foes,
//! enter the junction, wait at the internal junction while an oncoming vehicle is near or
//! inside, and cross in a gap. Every vehicle-step of SUMO's `--fcd-output` must match to 1e-6.
//! A permissive left in a lane shared with other movements is not modelled yet and refused.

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
        .join("../../tests/fixtures/permissive")
        .join(f)
}

#[test]
fn permissive_lefts_yield_as_in_sumo() {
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

    // the situations the test claims, in SUMO's own trajectories: left turners standing at the
    // waiting position inside the junction while the oncoming through movement has green, and
    // left turners that cross (enter the part after the internal junction) while it is green
    let through_green = |t: u32, left: &str| {
        let state = state_at(t).as_bytes();
        // the oncoming through link of the north left (link 2) is 7, of the south left (8) is 1
        if left.starts_with("nl.") {
            state[7] == b'G'
        } else {
            state[1] == b'G'
        }
    };
    let lefts = |id: &str| id.starts_with("nl.") || id.starts_with("sl.");
    let waited_inside = sumo_rows
        .iter()
        .filter(|((t, id), (lane, _, v))| {
            lefts(id) && (lane == ":C_2_0" || lane == ":C_8_0") && *v < 0.1 && through_green(*t, id)
        })
        .count();
    assert!(
        waited_inside >= 10,
        "left turners waiting inside the junction: {waited_inside} vehicle-steps"
    );
    let crossed_in_gaps = sumo_rows
        .iter()
        .filter(|((t, id), (lane, _, _))| {
            lefts(id) && (lane == ":C_12_0" || lane == ":C_14_0") && through_green(*t, id)
        })
        .count();
    assert!(
        crossed_in_gaps >= 10,
        "left turners crossing while the oncoming traffic has green: {crossed_in_gaps}"
    );
    common::assert_rows_match(&sumo_rows, &native_rows, END_S);
}

/// A permissive left whose lane also carries the through and right movements (netconvert's
/// default two-phase program on single-lane approaches) is refused, naming the shared lane.
#[test]
fn a_permissive_left_in_a_shared_lane_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let edges = std::fs::read_to_string(fixture("net.edg.xml"))
        .unwrap()
        .replace("numLanes=\"2\"", "numLanes=\"1\"");
    std::fs::write(dir.path().join("net.edg.xml"), edges).unwrap();
    let netconvert = find_sumo(None).unwrap().with_file_name("netconvert");
    let out = Command::new(netconvert)
        .arg("-n")
        .arg(fixture("net.nod.xml"))
        .arg("-e")
        .arg(dir.path().join("net.edg.xml"))
        .args(["--no-turnarounds", "true", "-o"])
        .arg(dir.path().join("net.net.xml"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (s, _) = Scenario::from_net(&dir.path().join("net.net.xml"), "C").unwrap();
    let refusals = greentime_scenario::support::signal_refusals(&s);
    assert_eq!(refusals.len(), 4, "{refusals:?}");
    assert!(
        refusals[0]
            .feature
            .contains("from a lane shared with other movements")
            && refusals[0].element.contains("link 2 (N2C_0 > C2E_0)"),
        "{refusals:?}"
    );
}
