//! Bad input gets one clear error naming the file, the line or field, and what was expected.

use std::path::Path;

use greentime_scenario::{Counts, DaySpec, Demand, Scenario, check_scale};

const HEADER: &str = "day,start,NBL,NBT,NBR,SBL,SBT,SBR,EBL,EBT,EBR,WBL,WBT,WBR";

fn counts_err(text: &str) -> String {
    let s = Scenario::default_scenario();
    Counts::parse(text, "my.csv", &s).unwrap_err().to_string()
}

fn assert_has(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "message {msg:?} lacks {p:?}");
    }
}

#[test]
fn missing_csv_column() {
    let m = counts_err(
        "day,start,NBL,NBT,NBR,SBL,SBT,SBR,EBL,EBR,WBL,WBT,WBR\nsun,00:00,1,1,1,1,1,1,1,1,1,1,1\n",
    );
    assert_has(
        &m,
        &[
            "my.csv",
            "line 1",
            "missing column `EBT`",
            "expected columns day,start,",
        ],
    );
}

#[test]
fn unknown_movement_column() {
    let m = counts_err(&format!(
        "{HEADER},XBT\nsun,00:00,1,1,1,1,1,1,1,1,1,1,1,1,1\n"
    ));
    assert_has(&m, &["my.csv", "line 1", "unknown movement `XBT`", "NBL"]);
}

#[test]
fn negative_count() {
    let m = counts_err(&format!("{HEADER}\nsun,00:00,1,1,1,1,1,1,1,-3,1,1,1,1\n"));
    assert_has(
        &m,
        &[
            "my.csv",
            "line 2",
            "column `EBT`",
            "`-3`",
            "non-negative integer",
        ],
    );
}

#[test]
fn non_integer_count() {
    let m = counts_err(&format!(
        "{HEADER}\nsun,00:00,1,1,1,1,1,1,1,1,1,1,1,1\nsun,01:00,1,2.5,1,1,1,1,1,1,1,1,1,1\n"
    ));
    assert_has(
        &m,
        &[
            "my.csv",
            "line 3",
            "column `NBT`",
            "`2.5`",
            "non-negative integer",
        ],
    );
}

#[test]
fn unknown_day_in_file_and_option() {
    let m = counts_err(&format!("{HEADER}\nfunday,00:00,1,1,1,1,1,1,1,1,1,1,1,1\n"));
    assert_has(
        &m,
        &["my.csv", "line 2", "column `day`", "`funday`", "sun, mon"],
    );
    let m = "mo".parse::<DaySpec>().unwrap_err().to_string();
    assert_has(&m, &["--day", "`mo`", "weekday", "weekdays", "sat"]);
}

#[test]
fn intervals_out_of_order() {
    let m = counts_err(&format!(
        "{HEADER}\nsun,00:00,1,1,1,1,1,1,1,1,1,1,1,1\nsun,02:00,1,1,1,1,1,1,1,1,1,1,1,1\nsun,01:00,1,1,1,1,1,1,1,1,1,1,1,1\n"
    ));
    assert_has(
        &m,
        &[
            "my.csv",
            "line 4",
            "column `start`",
            "out of order",
            "02:00",
        ],
    );
}

#[test]
fn interval_past_midnight() {
    let m = counts_err(&format!(
        "{HEADER}\nsun,23:00,1,1,1,1,1,1,1,1,1,1,1,1\nsun,24:00,1,1,1,1,1,1,1,1,1,1,1,1\n"
    ));
    assert_has(&m, &["my.csv", "line 3", "column `start`", "past 24:00"]);
    let m = counts_err(&format!("{HEADER}\nsun,7h,1,1,1,1,1,1,1,1,1,1,1,1\n"));
    assert_has(&m, &["my.csv", "line 2", "`7h`", "HH:MM"]);
}

#[test]
fn bad_scale() {
    for scale in [-1.0, 0.0, f64::NAN] {
        let m = check_scale(scale).unwrap_err().to_string();
        assert_has(&m, &["--scale", "positive factor"]);
    }
    let s = Scenario::default_scenario();
    let c = Counts::default_counts(&s);
    let p = c.profile(DaySpec::AverageWeekday, || 0).unwrap();
    assert!(Demand::new(&s, &p, -0.5).is_err());
}

/// The default scenario file with one edit, loaded next to the default net.
fn scenario_err(edit: impl Fn(&str) -> String) -> String {
    let dir = tempfile::tempdir().unwrap();
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/second-ring-road");
    std::fs::copy(
        src.join("intersection.net.xml"),
        dir.path().join("intersection.net.xml"),
    )
    .unwrap();
    let text = edit(&std::fs::read_to_string(src.join("scenario.toml")).unwrap());
    let path = dir.path().join("my.toml");
    std::fs::write(&path, text).unwrap();
    Scenario::from_file(&path).unwrap_err().to_string()
}

#[test]
fn movement_edge_not_in_net() {
    let m = scenario_err(|t| t.replace("EBL = { from = \"W2C\"", "EBL = { from = \"X2C\""));
    assert_has(
        &m,
        &[
            "my.toml",
            "movements.EBL.from",
            "edge `X2C` is not in the net",
        ],
    );
}

#[test]
fn movement_lane_not_in_net() {
    let m = scenario_err(|t| {
        t.replace(
            "EBL = { from = \"W2C\", to = \"C2N\", lanes = [3] }",
            "EBL = { from = \"W2C\", to = \"C2N\", lanes = [7] }",
        )
    });
    assert_has(
        &m,
        &[
            "my.toml",
            "movements.EBL.lanes",
            "lane `W2C_7` is not in the net",
            "lanes 0..4",
        ],
    );
}

#[test]
fn phase_state_of_wrong_length() {
    let m = scenario_err(|t| t.replace("green = \"rrrrrrGrrrrrrG\"", "green = \"rrrrrrGrrrrrG\""));
    assert_has(
        &m,
        &[
            "my.toml",
            "phases[1].green",
            "13 characters",
            "controls 14 links",
        ],
    );
}

#[test]
fn min_green_above_max_green() {
    let m = scenario_err(|t| t.replace("min_green_s = 15", "min_green_s = 70"));
    assert_has(
        &m,
        &[
            "my.toml",
            "min_green_s",
            "exceeds max_green_s = 60",
            "min_green_s <= max_green_s",
        ],
    );
}

#[test]
fn unreadable_net() {
    let m = scenario_err(|t| {
        t.replace(
            "net = \"intersection.net.xml\"",
            "net = \"missing.net.xml\"",
        )
    });
    assert_has(
        &m,
        &[
            "missing.net.xml",
            "expected the SUMO .net.xml named by `net` in",
            "my.toml",
        ],
    );
    let m = Scenario::from_parts(
        "name = \"x\"\nnet = \"n\"\n",
        "broken.toml",
        |_| unreachable!(),
    )
    .unwrap_err()
    .to_string();
    assert_has(&m, &["broken.toml", "missing field"]);
    let m = greentime_scenario::Net::parse("<net>\n  <edge id=\"a\">\n    <lane id=\"a_0\" index=\"0\" speed=\"x\" length=\"5\" shape=\"0,0 1,1\"/>\n  </edge>\n</net>\n", "bad.net.xml")
        .unwrap_err()
        .to_string();
    assert_has(
        &m,
        &["bad.net.xml", "line 3", "`speed`=\"x\" is not a number"],
    );
}

#[test]
fn default_inputs_are_valid() {
    let s = Scenario::default_scenario();
    assert_eq!(s.controlled_lanes.len(), 12);
    let c = Counts::default_counts(&s);
    let p = c.profile(DaySpec::AverageWeekday, || 0).unwrap();
    // the data README: the average weekday carries ~36,300 vehicles
    assert!(
        (p.total_veh() - 36_300.0).abs() < 500.0,
        "{}",
        p.total_veh()
    );
    let d = Demand::new(&s, &p, 1.15).unwrap();
    assert!((d.expected_veh(86_400) - 1.15 * p.total_veh()).abs() < 1e-6);
}

#[test]
fn detector_too_close_to_a_lane_end() {
    // 0 s puts the detectors on the stop lines
    let m = scenario_err(|t| t.replace("detector_gap_s = 2.0", "detector_gap_s = 0"));
    assert_has(
        &m,
        &[
            "my.toml",
            "detector_gap_s",
            "N2C_0",
            "0.0 m before",
            "at least 10 m",
        ],
    );
    // 30 s at 13.89 m/s is 416.7 m, beyond the start of the 383.2 m lane
    let m = scenario_err(|t| t.replace("detector_gap_s = 2.0", "detector_gap_s = 30"));
    assert_has(
        &m,
        &[
            "detector_gap_s",
            "416.7 m before its stop line",
            "383.2 m lane",
        ],
    );
    let m = scenario_err(|t| t.replace("detector_gap_s = 2.0", "detector_gap_s = -1"));
    assert_has(&m, &["detector_gap_s", "expected seconds >= 0"]);
}
