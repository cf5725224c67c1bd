//! Lane changing (issue 13, part 2, in progress): SUMO's LC2013 as driven by `MSLaneChanger`,
//! with instantaneous changes, on two-lane approaches to a light. Native engine vs `sumo`,
//! dawdling and speed spread off: every vehicle-step of SUMO's `--fcd-output` must match to
//! 1e-6, and each test asserts, in SUMO's own trajectories, that the changes it is about occur.

mod common;

use std::path::Path;

use common::Rows;

const END_S: u32 = 250;

/// Runs `tests/fixtures/<case>` on `sumo` and natively with lane changing on; asserts that
/// every vehicle-step agrees and returns SUMO's rows.
fn run_both(case: &str) -> Rows {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/fixtures")
        .join(case);
    // the native engine refuses these routes (lane changes are not all modelled yet); the
    // test switches lane changing on by hand
    let run = common::run_on_program(&dir, "J", END_S, |s, engine| engine.enable_lane_changes(s));
    let refusals = greentime_scenario::support::signal_refusals(&run.scenario);
    assert!(refusals.is_empty(), "{refusals:?}");
    assert!(!run.engine.lane_changes_left_the_model());
    common::assert_rows_match(&run.sumo, &run.native, END_S);
    run.sumo
}

/// The first two lanes `id` drives on, in SUMO's rows.
fn lanes_of(rows: &Rows, id: &str, n: usize) -> Vec<String> {
    let mut seen: Vec<(u32, String)> = rows
        .iter()
        .filter(|((_, v), _)| v == id)
        .map(|((t, _), (l, _, _))| (*t, l.clone()))
        .collect();
    seen.sort();
    seen.dedup_by(|a, b| a.1 == b.1);
    seen.into_iter().map(|(_, l)| l).take(n).collect()
}

/// Strategic changes (speed gain, keep right and cooperation off): vehicles that depart on the
/// lane that does not lead to their next edge change into the one that does once the distance
/// left falls below LC2013's look-ahead distance (to the right 10 s at the look-ahead speed plus
/// two vehicle lengths with gaps; to the left twice the time), less the occupation of the lanes
/// ahead; vehicles ahead and behind on the target lane are far enough not to block.
#[test]
fn vehicles_change_strategically_into_their_turn_lane_as_in_sumo() {
    let rows = run_both("lane-change");
    assert_eq!(lanes_of(&rows, "right", 2), ["AJ_1", "AJ_0"]);
    assert_eq!(lanes_of(&rows, "left", 2), ["AJ_0", "AJ_1"]);
    assert_eq!(lanes_of(&rows, "stay", 1), ["AJ_1"]);
}

/// SUMO's default parameters on an approach whose two lanes both lead on: a vehicle on the left
/// lane keeps right; a fast vehicle behind a slow one on the right lane passes it on the left
/// for speed gain and keeps right again once past it.
#[test]
fn vehicles_keep_right_and_pass_for_speed_gain_as_in_sumo() {
    let rows = run_both("lane-change-free");
    assert_eq!(lanes_of(&rows, "kr", 2), ["AJ_1", "AJ_0"]);
    assert_eq!(lanes_of(&rows, "fast", 3), ["AJ_0", "AJ_1", "AJ_0"]);
    assert_eq!(lanes_of(&rows, "slow", 1), ["AJ_0"]);
    assert!(
        !rows
            .iter()
            .any(|((_, v), (l, _, _))| v == "slow" && l == "AJ_1")
    );
}

/// A change into the turn lane blocked by a vehicle beside it on the target lane: when the
/// blocker is behind, the changer asks it to brake (LC2013's `informFollower`, applied in the
/// blocker's next speed by `_patchSpeed`) and changes once the gap is safe; when the blocker
/// is ahead, the changer falls back behind it (`informLeader`) and then changes.
#[test]
fn blocked_changes_ask_for_a_gap_as_in_sumo() {
    let rows = run_both("lane-change-blocked");
    assert_eq!(lanes_of(&rows, "fb.changer", 2), ["AJ_1", "AJ_0"]);
    assert_eq!(lanes_of(&rows, "lb.changer", 2), ["AJ_1", "AJ_0"]);
    // the follower braked for the changer, and the changer fell back behind the leader
    let speed = |t: u32, id: &str| rows[&(t, id.to_string())].2;
    assert!(
        speed(25, "fb.blocker") < 10.0,
        "{}",
        speed(25, "fb.blocker")
    );
    assert!(
        speed(175, "lb.changer") < 12.0,
        "{}",
        speed(175, "lb.changer")
    );
}
