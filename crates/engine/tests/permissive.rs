//! Permissive left turns (`g` links that yield to the oncoming `G` through traffic) on `sumo`
//! (the net's own program, with a protected left phase after each permissive one), dawdling and
//! speed spread off: the left turners enter the junction, wait at the internal junction when an
//! oncoming vehicle is near and cross in a gap. The native engine does not yield yet (issue 13;
//! its right-of-way table is built, `greentime_engine::right_of_way`), so it must refuse the
//! scenario rather than run it wrongly; the trajectories below are the target it will be held to
//! (every vehicle-step of SUMO's `--fcd-output` within 1e-6), and how far off it is today when
//! forced is printed.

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
fn sumo_yields_inside_the_junction_and_the_native_engine_refuses_until_it_does() {
    let sumo = find_sumo(None).unwrap_or_else(|e| panic!("this test needs SUMO: {e}"));
    let (s, _) = Scenario::from_net(&fixture("net.net.xml"), "C").unwrap();
    let set = RouteSet::from_files(&[&fixture("demand.rou.xml")], &s.net, 0).unwrap();
    let real = set.realise(&s.net, 0, 0, END_S).unwrap();
    let refusals = greentime_scenario::support::demand_refusals(&s, &set, &real);
    assert!(refusals.is_empty(), "{refusals:?}");
    let refusals = greentime_scenario::support::signal_refusals(&s);
    // the two permissive lefts of each green, each against its oncoming through movement
    assert_eq!(refusals.len(), 4, "{refusals:?}");
    assert!(
        refusals[0].element.contains("link 2 (N2C_1 > C2E_1)")
            && refusals[0]
                .element
                .contains("yields to link 7 (S2C_0 > C2N_0)"),
        "{refusals:?}"
    );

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

    // the situations the test claims, in SUMO's own trajectories: a left turner standing at
    // the waiting position inside the junction while the oncoming traffic has green, and
    // crossing later in a gap
    let waited_inside = sumo_rows
        .iter()
        .filter(|((_, id), (lane, _, v))| {
            (id.starts_with("nl.") || id.starts_with("sl.")) && lane.starts_with(":C_") && *v < 0.1
        })
        .count();
    assert!(
        waited_inside >= 10,
        "left turners waiting inside the junction: {waited_inside} vehicle-steps"
    );
    // forced to run, the native engine treats the `g` as protected: the left turners do not
    // slow down to look for foes, and the trajectories part at the first of them
    let differ = sumo_rows
        .iter()
        .filter(|(k, (lane, pos, speed))| {
            native_rows.get(*k).is_none_or(|(nl, np, ns)| {
                nl != lane || (np - pos).abs() > 1e-6 || (ns - speed).abs() > 1e-6
            })
        })
        .count();
    eprintln!(
        "native vs SUMO: {differ} of {} vehicle-steps differ",
        sumo_rows.len()
    );
    assert!(
        differ > 0,
        "the native engine would already yield as SUMO does: lift the refusal"
    );
}
