//! Approach networks (issue 13): routes over several edges and an unsignalised priority
//! junction before the controlled light. A minor road joins the major road at junction `P`
//! 200 m upstream of traffic light `C`; its vehicles slow down to look for the major stream,
//! wait at the stop line and merge in its gaps (SUMO's `m` links: `MSLink::opened`,
//! `blockedByFoe`, `computeFoeArrivalTimeBraking`), then both streams cross the light. Native
//! engine vs `sumo`, dawdling and speed spread off: every vehicle-step of SUMO's
//! `--fcd-output` must match to 1e-6.

mod common;

use std::path::{Path, PathBuf};

const END_S: u32 = 600;

fn fixture_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/fixtures/priority-approach")
}

#[test]
fn a_minor_road_merges_at_a_priority_junction_as_in_sumo() {
    let run = common::run_on_program(&fixture_dir(), "C", END_S, |_, _| {});
    assert!(run.demand_refusals.is_empty(), "{:?}", run.demand_refusals);
    let refusals = greentime_scenario::support::signal_refusals(&run.scenario);
    assert!(refusals.is_empty(), "{refusals:?}");
    let (sumo_rows, native_rows) = (&run.sumo, &run.native);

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
    common::assert_rows_match(sumo_rows, native_rows, END_S);
}
