//! Permissive left turns (`g` links that yield to the oncoming `G` through traffic) on the
//! native engine and on `sumo` (the net's own program, with a protected left phase after each
//! permissive one), dawdling and speed spread off: the left turners slow down to look for foes,
//! enter the junction, wait at the internal junction while an oncoming vehicle is near or
//! inside, and cross in a gap. Every vehicle-step of SUMO's `--fcd-output` must match to 1e-6.
//! Lefts that share their lane with the through movement are tested the same way.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use greentime_scenario::Scenario;
use greentime_sumo::find_sumo;

const END_S: u32 = 600;

fn fixture_dir(case: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/fixtures")
        .join(case)
}

#[test]
fn permissive_lefts_yield_as_in_sumo() {
    let run = common::run_on_program(&fixture_dir("permissive"), "C", END_S, |_, _| {});
    assert!(run.demand_refusals.is_empty(), "{:?}", run.demand_refusals);
    let refusals = greentime_scenario::support::signal_refusals(&run.scenario);
    assert!(refusals.is_empty(), "{refusals:?}");
    let (sumo_rows, native_rows) = (&run.sumo, &run.native);
    let state_at = |t: u32| run.state_at(t);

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
    common::assert_rows_match(sumo_rows, native_rows, END_S);
}

/// Single-lane approaches and netconvert's two-phase program: each left turn shares its lane
/// with the through and right movements. The left turners wait inside the junction, just past
/// the point where they leave the through lane, and hold up the vehicles behind them from the
/// same lane (SUMO's same-source conflicts, with the second part of the split left turn);
/// every vehicle-step must match SUMO's to 1e-6.
#[test]
fn shared_lane_lefts_hold_up_their_lane_as_in_sumo() {
    let run = common::run_on_program(&fixture_dir("permissive-shared"), "C", END_S, |_, _| {});
    assert!(run.demand_refusals.is_empty(), "{:?}", run.demand_refusals);
    let refusals = greentime_scenario::support::signal_refusals(&run.scenario);
    assert!(refusals.is_empty(), "{refusals:?}");
    let (sumo_rows, native_rows) = (&run.sumo, &run.native);
    let state_at = |t: u32| run.state_at(t);

    // per approach (by the flows' first letter): its lane, its left turn's first internal lane
    // (where a left turner waits) and the left's link index
    let approach = |id: &str| match id.as_bytes()[0] {
        b'n' => ("N2C_0", ":C_2_0", 2),
        b'e' => ("E2C_0", ":C_5_0", 5),
        b's' => ("S2C_0", ":C_8_0", 8),
        _ => ("W2C_0", ":C_11_0", 11),
    };
    let is_left = |id: &str| id.as_bytes().get(1) == Some(&b'l');
    let mut waiting_left: std::collections::HashSet<(u32, &str)> = Default::default();
    for ((t, id), (lane, _, v)) in sumo_rows {
        if is_left(id) && lane == approach(id).1 && *v < 0.1 {
            waiting_left.insert((*t, approach(id).0));
        }
    }
    // a through or right vehicle standing on its approach lane while its approach has green,
    // behind a left turner from the same lane that waits inside the junction
    let held_up = sumo_rows
        .iter()
        .filter(|((t, id), (lane, _, v))| {
            let (from, _, left_link) = approach(id);
            !is_left(id)
                && lane == from
                && *v < 0.1
                && state_at(*t).as_bytes()[left_link] == b'g'
                && waiting_left.contains(&(*t, from))
        })
        .count();
    assert!(
        held_up >= 10,
        "vehicles held up behind a waiting left turner: {held_up} vehicle-steps"
    );
    let waited_inside = waiting_left
        .iter()
        .filter(|(t, from)| {
            let link = ["N2C_0", "E2C_0", "S2C_0", "W2C_0"]
                .iter()
                .position(|f| f == from)
                .unwrap()
                * 3
                + 2;
            state_at(*t).as_bytes()[link] == b'g'
        })
        .count();
    assert!(
        waited_inside >= 10,
        "left turners waiting inside the junction on green: {waited_inside} steps"
    );
    common::assert_rows_match(sumo_rows, native_rows, END_S);
}

/// A permissive left in a net built without internal lanes has no internal junction to wait
/// at, which the native engine does not model: refused, naming why.
#[test]
fn a_permissive_left_without_an_internal_junction_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let shared =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/fixtures/permissive-shared");
    let netconvert = find_sumo(None).unwrap().with_file_name("netconvert");
    let out = Command::new(netconvert)
        .arg("-n")
        .arg(shared.join("net.nod.xml"))
        .arg("-e")
        .arg(shared.join("net.edg.xml"))
        .args([
            "--no-turnarounds",
            "true",
            "--no-internal-links",
            "true",
            "-o",
        ])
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
            .contains("without an internal junction to wait at")
            && refusals[0].element.contains("link 2 (N2C_0 > C2E_0)"),
        "{refusals:?}"
    );
}
