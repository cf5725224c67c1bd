//! A route file's vehicles on the native engine and on `sumo` (its own program: unequal
//! yellows, all-reds, an offset, a begin time that lands inside the cycle), with dawdling and
//! speed spread off: mixed types (car, truck, bus, van from a type distribution), the
//! departure rules (departLane best_prob/best/free/first/random/number, departPos
//! base/number/last/random, departSpeed avg/max/desired/speedLimit/last/number (random speeds are each simulator's own draw)), trips
//! and flows of every kind. Every vehicle-step of SUMO's `--fcd-output` must match to 1e-6, and
//! the run's CO2 and fuel SUMO's tripinfo.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use greentime_engine::{Departures, Engine, EngineConfig};
use greentime_scenario::Scenario;
use greentime_scenario::routes::RouteSet;
use greentime_simulator::Simulator;
use greentime_sumo::{SignalProgram, find_sumo, read_fcd, realisation_xml};

const BEGIN_S: u32 = 100;
const END_S: u32 = 700;

fn fixture(f: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/fixtures/routes-t")
        .join(f)
}

#[test]
fn route_file_vehicles_match_sumo_fcd_exactly() {
    let sumo = find_sumo(None).unwrap_or_else(|e| panic!("this test needs SUMO: {e}"));
    let (s, _) = Scenario::from_net(&fixture("net.net.xml"), "C").unwrap();
    let set = RouteSet::from_files(&[&fixture("demand.rou.xml")], &s.net, BEGIN_S).unwrap();
    assert!(set.warnings.is_empty(), "{:?}", set.warnings);
    let real = set.realise(&s.net, 0, BEGIN_S, END_S).unwrap();
    let refusals = greentime_scenario::support::demand_refusals(&s, &set, &real);
    assert!(refusals.is_empty(), "{refusals:?}");

    // SUMO with the net's own program
    let dir = tempfile::tempdir().unwrap();
    let routes = dir.path().join("routes.rou.xml");
    std::fs::write(&routes, realisation_xml(&real)).unwrap();
    let (fcd_path, ti_path) = (dir.path().join("fcd.xml"), dir.path().join("ti.xml"));
    let out = Command::new(&sumo)
        .arg("-n")
        .arg(fixture("net.net.xml"))
        .arg("-r")
        .arg(&routes)
        .args(["--begin", &BEGIN_S.to_string(), "--end", &END_S.to_string()])
        .arg("--fcd-output")
        .arg(&fcd_path)
        .args(["--precision", "10"])
        .arg("--tripinfo-output")
        .arg(&ti_path)
        .args([
            "--device.emissions.probability",
            "1",
            "--no-step-log",
            "true",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let sumo_rows = common::sumo_rows(read_fcd(&fcd_path).unwrap());

    // native, with the program's state of each second (SUMO's cycle starts at the offset)
    let program = SignalProgram::program(&s.signal);
    let state_at = |t: u32| program.state_at(t);
    let mut engine = Engine::new(
        &s,
        Departures::Routes(real.clone()),
        EngineConfig {
            begin_s: BEGIN_S,
            ..EngineConfig::default()
        },
    );
    let native_rows = common::native_rows(&s, &mut engine, BEGIN_S, END_S, state_at);
    let totals = engine.finish().unwrap();
    common::print_debug_vehicles(&sumo_rows, &native_rows, BEGIN_S, END_S, state_at, |id| {
        let d = real.departures.iter().find(|d| d.id == id);
        format!(
            "{:?}",
            d.map(|d| (&real.types[d.vtype].id, d.depart_ms, d.lane, d.pos, d.speed))
        )
    });

    // the situations the test claims: types, lanes, a vehicle that waits to enter, queues
    let types: std::collections::BTreeSet<&str> = real
        .departures
        .iter()
        .map(|d| real.types[d.vtype].id.as_str())
        .collect();
    assert_eq!(
        types.into_iter().collect::<Vec<_>>(),
        ["bus", "car", "truck", "van"]
    );
    let lanes_used: std::collections::BTreeSet<&str> = sumo_rows
        .iter()
        .filter(|((_, id), _)| id.starts_with("we."))
        .map(|(_, (lane, _, _))| lane.as_str())
        .filter(|l| l.starts_with("W2C"))
        .collect();
    assert_eq!(
        lanes_used.len(),
        2,
        "best_prob spreads the through traffic over both lanes"
    );
    let halted = sumo_rows
        .values()
        .filter(|(l, _, v)| *v < 0.1 && !l.starts_with(':'))
        .count();
    assert!(halted > 300, "queues at red: {halted} halted vehicle-steps");
    let first_seen = |id: &str| {
        sumo_rows
            .keys()
            .filter(|(_, i)| i == id)
            .map(|(t, _)| *t)
            .min()
    };
    let delayed = real
        .departures
        .iter()
        .filter(|d| first_seen(&d.id).is_some_and(|t| t > d.depart_step_s()))
        .count();
    assert!(delayed >= 3, "vehicles that wait to enter: {delayed}");
    // begin 100 lands 93 s after the offset: 28 s into the 65-s cycle, in the first phase's
    // yellow
    let start = s.signal.start_at(BEGIN_S);
    assert_eq!((start.phase, start.into_s), (0, 28));

    common::assert_rows_match(&sumo_rows, &native_rows, END_S);
    // emissions of the arrived vehicles, every class's coefficients
    common::assert_emissions_match(&totals, &ti_path);
}
