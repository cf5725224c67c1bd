//! Exact dynamics: with sigma = 0, speed factor 1 and explicit departures, the native engine's
//! positions and speeds equal those of real SUMO (`--fcd-output`) within 1e-6 at every
//! vehicle-step, through free flow, queues at red, discharge, yellow decisions, turns through
//! internal lanes and blocked insertion; and the arrived vehicles' CO2 and fuel equal SUMO's
//! tripinfo emissions (HBEFA4) within 1e-6. Needs `sumo` (the project's setup installs it).

mod common;

use std::collections::HashMap;
use std::path::Path;

use greentime_engine::{Departures, Engine, EngineConfig, ExplicitDeparture};
use greentime_scenario::{Scenario, VehicleType};
use greentime_simulator::Simulator;
use greentime_sumo::standalone::{RunOptions, read_fcd, run};
use greentime_sumo::{RouteVehicle, Routes, SignalProgram, export_scenario, find_sumo};

const END_S: u32 = 420;

fn scenario() -> Scenario {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/fixtures/small/scenario.toml");
    Scenario::from_file(&path).expect("fixture scenario")
}

/// A signal program with unequal greens so that every phase change lands at a different moment.
fn program(s: &Scenario) -> SignalProgram {
    let p = &s.signal.phases;
    SignalProgram {
        offset_s: 0,
        phases: vec![
            (p[0].green.clone(), 24),
            (p[0].yellow().to_string(), 3),
            (p[1].green.clone(), 12),
            (p[1].yellow().to_string(), 3),
            (p[2].green.clone(), 20),
            (p[2].yellow().to_string(), 3),
            (p[3].green.clone(), 10),
            (p[3].yellow().to_string(), 3),
        ],
    }
}

/// (movement, lane index, departure times)
fn departures() -> Vec<(&'static str, usize, Vec<u32>)> {
    let every = |from: u32, to: u32, gaps: &[u32]| {
        let mut t = from;
        let mut out = Vec::new();
        let mut i = 0;
        while t <= to {
            out.push(t);
            t += gaps[i % gaps.len()];
            i += 1;
        }
        out
    };
    vec![
        // arterial through: a steady stream across several cycles (free flow, queues, yellow)
        ("EBT", 1, every(0, 300, &[3, 2, 4, 3, 5])),
        // a burst that queues back to the lane start: insertion is blocked for a while
        ("EBT", 2, every(40, 75, &[1])),
        ("EBR", 0, every(5, 250, &[7, 9])),
        // protected lefts arriving during red, discharged early in their green
        ("EBL", 3, vec![10, 14, 19, 90, 93, 97]),
        ("WBT", 1, every(2, 260, &[4, 6, 3])),
        ("WBL", 3, vec![12, 95]),
        // shared through/right lane: right-turners overhang the lane while others follow
        ("NBT", 0, every(1, 240, &[5, 4, 8])),
        ("NBR", 0, every(3, 240, &[11, 13])),
        ("NBL", 1, vec![20, 26, 110]),
        ("SBT", 0, every(4, 230, &[6, 7])),
        ("SBL", 1, vec![30, 120]),
    ]
}

#[test]
fn native_matches_sumo_fcd_exactly() {
    let sumo = find_sumo(None).unwrap_or_else(|e| panic!("this test needs SUMO: {e}"));
    let s = scenario();
    let vtype = VehicleType {
        sigma: 0.0,
        speed_dev: 0.0,
        ..VehicleType::default()
    };
    let program = program(&s);

    let mut route_vehicles = Vec::new();
    let mut explicit = Vec::new();
    for (movement, lane, times) in departures() {
        let m = s
            .movements
            .iter()
            .find(|m| m.name == movement)
            .expect("movement");
        let k = m
            .lanes
            .iter()
            .position(|&l| l == lane)
            .expect("lane of movement");
        for t in times {
            let id = format!("{movement}{lane}_{t}");
            route_vehicles.push(RouteVehicle {
                id: id.clone(),
                depart_s: t,
                from_edge: m.from_edge.clone(),
                to_edge: m.to_edge.clone(),
                depart_lane: lane,
            });
            explicit.push(ExplicitDeparture {
                name: id,
                time_s: t,
                path: m.paths[k].clone(),
                speed_factor: Some(1.0),
            });
        }
    }

    // SUMO
    let dir = tempfile::tempdir().unwrap();
    let exported = export_scenario(
        dir.path(),
        &s,
        Routes::Vehicles(&route_vehicles),
        &vtype,
        Some(&program),
        END_S,
    )
    .unwrap();
    let out = run(
        &sumo,
        &exported,
        &RunOptions {
            seed: 0,
            end_s: END_S,
            fcd: true,
            tripinfo: true,
        },
    )
    .unwrap();
    let sumo_rows = common::sumo_rows(read_fcd(out.fcd.as_deref().unwrap()).unwrap());

    // native
    let mut engine = Engine::new(
        &s,
        Departures::Explicit(explicit),
        EngineConfig {
            vtype,
            ..EngineConfig::default()
        },
    );
    let state_at = |t: u32| program.state_at(t);
    let native_rows = common::native_rows(&s, &mut engine, 0, END_S, state_at);
    common::print_debug_vehicles(&sumo_rows, &native_rows, 0, END_S, state_at, |_| {
        String::new()
    });

    // coverage: the situations the test claims to exercise actually happen
    let mut halted = 0;
    let mut on_internal = HashMap::<char, usize>::new();
    let mut first_seen: HashMap<&str, u32> = HashMap::new();
    for ((t, id), (lane, _pos, speed)) in &sumo_rows {
        if *speed < 0.1 && !lane.starts_with(':') {
            halted += 1;
        }
        if lane.starts_with(':') {
            *on_internal.entry(id.chars().nth(2).unwrap()).or_default() += 1;
        }
        let e = first_seen.entry(id.as_str()).or_insert(*t);
        *e = (*e).min(*t);
    }
    assert!(
        halted > 200,
        "queues at red: only {halted} halted vehicle-steps"
    );
    for turn in ['T', 'R', 'L'] {
        assert!(
            on_internal.get(&turn).copied().unwrap_or(0) > 5,
            "movement kind {turn} on internal lanes: {on_internal:?}"
        );
    }
    let blocked = route_vehicles
        .iter()
        .filter(|v| {
            first_seen
                .get(v.id.as_str())
                .is_some_and(|&t| t > v.depart_s)
        })
        .count();
    assert!(blocked >= 3, "blocked insertions: {blocked}");
    let (mut passed_yellow, mut stopped_yellow) = (0, 0);
    for v in &route_vehicles {
        let m = s
            .movements
            .iter()
            .find(|m| m.from_edge == v.from_edge && m.to_edge == v.to_edge)
            .unwrap();
        let link = s
            .net
            .link_index(
                s.net
                    .lane(&format!("{}_{}", v.from_edge, v.depart_lane))
                    .unwrap(),
                &m.to_edge,
                "C",
            )
            .unwrap();
        for t in 1..END_S {
            let (Some(a), Some(b)) = (
                sumo_rows.get(&(t - 1, v.id.clone())),
                sumo_rows.get(&(t, v.id.clone())),
            ) else {
                continue;
            };
            let state = program.state_at(t).as_bytes()[link];
            if state == b'y' && !a.0.starts_with(':') && b.0.starts_with(':') {
                passed_yellow += 1;
            }
            // was moving when its yellow began, and slowing to a halt before the line
            let began = program.state_at(t - 1).as_bytes()[link] != b'y' && state == b'y';
            if began && !b.0.starts_with(':') && a.2 > 3.0 && b.2 < a.2 {
                stopped_yellow += 1;
            }
        }
    }
    assert!(
        passed_yellow >= 2,
        "vehicles passing at yellow: {passed_yellow}"
    );
    assert!(
        stopped_yellow >= 2,
        "vehicles stopping for yellow: {stopped_yellow}"
    );

    common::assert_rows_match(&sumo_rows, &native_rows, END_S);
    // emissions of the arrived vehicles (HBEFA4 of the default passenger car): a wrong
    // coefficient, or an emission step counted twice or missed, shows here
    let totals = engine.finish().unwrap();
    let arrived = common::assert_emissions_match(&totals, out.tripinfo.as_deref().unwrap());
    assert!(arrived > 100, "only {arrived} vehicles arrived");
}
