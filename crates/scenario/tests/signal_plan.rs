//! The signal plan from a scenario file: per-phase bounds, program greens, yellows and
//! all-reds, explicit transitions, the program's position at a begin time.

mod common;

use greentime_scenario::{ProgramStart, Scenario, Stage};

/// The default scenario file with `edit` applied, loaded next to the default net.
fn load(edit: impl Fn(&str) -> String) -> Result<Scenario, String> {
    common::scenario_with(edit, |n| n.to_string()).map_err(|e| e.to_string())
}

#[test]
fn the_study_plan_is_four_phases_with_a_3_s_yellow() {
    let s = Scenario::default_scenario();
    assert_eq!(s.signal.phases.len(), 4);
    for p in &s.signal.phases {
        assert_eq!(p.transition.len(), 1);
        assert_eq!(p.transition[0].duration_s, 3);
        assert_eq!(p.transition[0].state, p.green.replace(['G', 'g'], "y"));
        assert_eq!(
            (p.min_green_s, p.max_green_s, p.program_green_s),
            (15, 60, 30)
        );
    }
    assert_eq!(s.signal.cycle_s(), 132);
    assert_eq!(s.signal.lost_time_s(), 12);
    // the fingerprint recorded with the shipped policy and the reproduction
    assert_eq!(s.fingerprint(), "22585d7e73cfc13a");
}

#[test]
fn per_phase_bounds_greens_yellows_and_all_red() {
    let s = load(|t| {
        t.replace(
            "name = \"east-west left\"\ngreen = \"rrrrrrGrrrrrrG\"",
            "name = \"east-west left\"\ngreen = \"rrrrrrGrrrrrrG\"\nmin_green_s = 5\nmax_green_s = 20\ngreen_s = 6\nyellow_s = 2\nall_red_s = 1",
        )
        .replace("fixed_green_s = 30", "fixed_green_s = 30\nall_red_s = 2")
    })
    .unwrap();
    let left = &s.signal.phases[1];
    assert_eq!(
        (left.min_green_s, left.max_green_s, left.program_green_s),
        (5, 20, 6)
    );
    assert_eq!(
        left.transition,
        vec![
            Stage {
                state: "rrrrrryrrrrrry".into(),
                duration_s: 2
            },
            Stage {
                state: "rrrrrrrrrrrrrr".into(),
                duration_s: 1
            }
        ]
    );
    // the other phases: the file's yellow (3 s) and all-red (2 s)
    let through = &s.signal.phases[0];
    assert_eq!(through.transition_s(), 5);
    assert_eq!(through.transition[1].state, "rrrrrrrrrrrrrr");
    assert_eq!(s.signal.cycle_s(), 30 + 5 + 6 + 3 + 30 + 5 + 30 + 5);
    assert_eq!(s.signal.green_bounds_s(), (5, 60));
    assert_ne!(s.fingerprint(), Scenario::default_scenario().fingerprint());
}

#[test]
fn explicit_transitions_and_zero_length_stages() {
    let s = load(|t| {
        t.replace(
            "green = \"rrrGGGrrrrGGGr\"",
            "green = \"rrrGGGrrrrGGGr\"\ntransitions = [{ state = \"rrryyyrrrryyyr\", duration_s = 4 }, { state = \"rrrrrrrrrrrrrr\", duration_s = 0 }, { state = \"rrrrrrGrrrrrrr\", duration_s = 2 }]",
        )
    })
    .unwrap();
    let p = &s.signal.phases[0];
    assert_eq!(p.transition.len(), 2, "the 0-s stage is left out");
    assert_eq!(p.transition[1].state, "rrrrrrGrrrrrrr");
    assert_eq!(p.transition_s(), 6);
    assert_eq!(p.yellow(), "rrryyyrrrryyyr");
}

#[test]
fn bad_plans_name_the_key() {
    let e = load(|t| {
        t.replace(
            "green = \"rrrGGGrrrrGGGr\"",
            "green = \"rrrGGGrrrrGGGr\"\nyellow_s = 2\ntransitions = [{ state = \"rrryyyrrrryyyr\", duration_s = 4 }]",
        )
    })
    .unwrap_err();
    assert!(
        e.contains("phases[0].yellow_s") && e.contains("together with `transitions`"),
        "{e}"
    );
    let e = load(|t| {
        t.replace(
            "green = \"rrrGGGrrrrGGGr\"",
            "green = \"rrrGGGrrrrGGGr\"\ntransitions = [{ state = \"rrryyyrrrryyy\", duration_s = 4 }]",
        )
    })
    .unwrap_err();
    assert!(
        e.contains("phases[0].transitions[0].state") && e.contains("13 characters"),
        "{e}"
    );
    let e = load(|t| {
        t.replace(
            "green = \"rrrGGGrrrrGGGr\"",
            "green = \"rrrGGGrrrrGGGr\"\nmin_green_s = 40\nmax_green_s = 20",
        )
    })
    .unwrap_err();
    assert!(
        e.contains("phases[0].min_green_s") && e.contains("exceeds"),
        "{e}"
    );
    let e = load(|t| {
        t.replace(
            "green = \"rrrGGGrrrrGGGr\"",
            "green = \"rrrGGGrrrrGGGr\"\nmax_green_s = 20",
        )
    })
    .unwrap_err();
    assert!(
        e.contains("phases[0].green_s") && e.contains("program green 30 s"),
        "{e}"
    );
}

#[test]
fn the_program_position_at_a_begin_time_follows_the_offset() {
    let s = load(|t| t.replace("fixed_green_s = 30", "fixed_green_s = 30\noffset_s = 10")).unwrap();
    let plan = &s.signal;
    // cycle 132 s, phases start at offset + 0, 33, 66, 99
    assert_eq!(
        plan.start_at(10),
        ProgramStart {
            phase: 0,
            into_s: 0
        }
    );
    assert_eq!(
        plan.start_at(0),
        ProgramStart {
            phase: 3,
            into_s: 23
        }
    );
    assert_eq!(
        plan.start_at(10 + 33 + 31),
        ProgramStart {
            phase: 1,
            into_s: 31
        }
    );
    assert_eq!(
        plan.start_at(10 + 132 * 100 + 66),
        ProgramStart {
            phase: 2,
            into_s: 0
        }
    );
    let plain = Scenario::default_scenario();
    assert_eq!(plain.signal.start_at(0), ProgramStart::default());
    // 25200 = 190 cycles + 120 s: phase 3 starts at 99
    assert_eq!(
        plain.signal.start_at(25_200),
        ProgramStart {
            phase: 3,
            into_s: 21
        }
    );
}
