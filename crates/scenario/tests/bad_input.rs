//! Bad input gets one clear error naming the file, the line or field, and what was expected.

mod common;

use common::scenario_with;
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
    scenario_with(edit, |n| n.to_string())
        .unwrap_err()
        .to_string()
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
            "(edge `W2C` has lanes 0 to 3)",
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
fn signal_times_beyond_an_hour_are_errors() {
    let m = scenario_err(|t| t.replace("yellow_s = 3", "yellow_s = 4000000000"));
    assert_has(&m, &["my.toml", "field `yellow_s`", "more than an hour"]);
    let m = scenario_err(|t| t.replace("max_green_s = 60", "max_green_s = 7200"));
    assert_has(&m, &["my.toml", "field `max_green_s`", "more than an hour"]);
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

/// `n` rows of `day` from `start` every `step_min` minutes, each with one vehicle per movement.
fn rows(day: &str, start_min: u32, step_min: u32, n: u32) -> String {
    (0..n)
        .map(|i| {
            let t = start_min + i * step_min;
            format!(
                "{day},{:02}:{:02},1,1,1,1,1,1,1,1,1,1,1,1\n",
                t / 60,
                t % 60
            )
        })
        .collect()
}

#[test]
fn a_missing_row_is_an_error_not_a_stretched_interval() {
    // 02:00 missing from an hourly day
    let mut day = rows("sun", 0, 60, 2);
    day += &rows("sun", 180, 60, 21);
    let m = counts_err(&format!("{HEADER}\n{day}"));
    assert_has(
        &m,
        &[
            "my.csv",
            "line 4",
            "column `start`",
            "sun jumps from 01:00 to 03:00",
            "60 min apart",
            "the 02:00 row is missing",
            "one row every 60 min from 00:00 to 23:00",
        ],
    );
    // the day's last row missing
    let m = counts_err(&format!("{HEADER}\n{}", rows("sun", 0, 60, 23)));
    assert_has(
        &m,
        &[
            "line 24",
            "sun's last row starts at 22:00",
            "starts at 23:00",
        ],
    );
    // an extra row between two others
    let mut day = rows("sun", 0, 60, 3);
    day += "sun,02:30,1,1,1,1,1,1,1,1,1,1,1,1\n";
    day += &rows("sun", 180, 60, 21);
    let m = counts_err(&format!("{HEADER}\n{day}"));
    assert_has(
        &m,
        &["line 5", "sun jumps from 02:00 to 02:30", "30 min after"],
    );
}

#[test]
fn a_day_without_a_midnight_row_is_an_error() {
    let m = counts_err(&format!("{HEADER}\n{}", rows("mon", 60, 60, 23)));
    assert_has(
        &m,
        &[
            "my.csv",
            "line 2",
            "column `start`",
            "mon's first row starts at 01:00",
            "no traffic before it",
        ],
    );
}

#[test]
fn evenly_spaced_rows_of_any_length_are_valid() {
    let s = Scenario::default_scenario();
    for (step, n) in [(15, 96), (60, 24), (24 * 60, 1)] {
        let text = format!(
            "{HEADER}\n{}{}",
            rows("sun", 0, step, n),
            rows("fri", 0, step, n)
        );
        let c = Counts::parse(&text, "ok.csv", &s).unwrap();
        let p = c
            .profile(DaySpec::One(greentime_scenario::Day::Fri), || 0)
            .unwrap();
        assert_eq!(p.intervals.len() as u32, n);
        assert_eq!(p.intervals.last().unwrap().end_s, 86_400);
    }
}

#[test]
fn demand_and_horizon_are_bounded() {
    use greentime_scenario::{MAX_VEHICLES_PER_RUN, check_horizon};
    let s = Scenario::default_scenario();
    let c = Counts::default_counts(&s);
    let p = c.profile(DaySpec::AverageWeekday, || 0).unwrap();
    let fine = Demand::new(&s, &p, 10.0).unwrap();
    assert!(fine.check_size(86_400, "week.csv").is_ok());
    let huge = Demand::new(&s, &p, 1e9).unwrap();
    let m = huge.check_size(86_400, "week.csv").unwrap_err().to_string();
    assert_has(
        &m,
        &[
            "--scale",
            "weekday ×1000000000",
            "36281400000000 vehicles in 86400 s",
            "at most 400000 vehicles per run",
            "week.csv",
        ],
    );
    // the bound counts the horizon only
    let short = (MAX_VEHICLES_PER_RUN / fine.expected_veh(3600) * 10.0).floor() * 0.99;
    assert!(
        Demand::new(&s, &p, short)
            .unwrap()
            .check_size(3600, "w")
            .is_ok()
    );
    assert!(
        Demand::new(&s, &p, short)
            .unwrap()
            .check_size(86_400, "w")
            .is_err()
    );
    assert_eq!(check_horizon(86_400, "w").unwrap(), 86_400);
    let m = check_horizon(172_800, "week.csv").unwrap_err().to_string();
    assert_has(
        &m,
        &[
            "--horizon",
            "172800 s is longer than the day",
            "week.csv",
            "at most 86400",
        ],
    );
    let m = check_horizon(0, "week.csv").unwrap_err().to_string();
    assert_has(&m, &["--horizon", "positive"]);
}

/// The 1-based line of the first occurrence of `needle` in the default net.
fn net_line(needle: &str) -> usize {
    let net = greentime_scenario::DEFAULT_NET_XML;
    net[..net.find(needle).unwrap()].matches('\n').count() + 1
}

fn net_err(edit_net: impl Fn(&str) -> String) -> String {
    scenario_with(|t| t.to_string(), edit_net)
        .unwrap_err()
        .to_string()
}

#[test]
fn a_net_without_its_traffic_light_program_is_an_error() {
    let m = net_err(|n| {
        let (a, b) = (
            n.find("    <tlLogic").unwrap(),
            n.find("</tlLogic>").unwrap(),
        );
        format!("{}{}", &n[..a], &n[b + "</tlLogic>".len()..])
    });
    assert_has(
        &m,
        &[
            "intersection.net.xml",
            "controlled by traffic light `C`",
            "no <tlLogic id=\"C\">",
        ],
    );
    assert!(m.contains(", line "), "{m}");
}

#[test]
fn a_link_index_beyond_the_program_names_the_connection() {
    let conn = r#"<connection from="W2C" to="C2N" fromLane="3" toLane="1" via=":C_13_0" tl="C" linkIndex="13""#;
    let line = net_line(conn);
    let m = net_err(|n| n.replace(conn, &conn.replace("linkIndex=\"13\"", "linkIndex=\"99\"")));
    assert_has(
        &m,
        &[
            "intersection.net.xml",
            &format!("line {line}"),
            "linkIndex=\"99\" is out of range",
            "14-character states, for links 0 to 13",
        ],
    );
}

#[test]
fn a_truncated_net_is_reported_where_it_stops() {
    let m = net_err(|n| n[..3000].to_string());
    let lines = greentime_scenario::DEFAULT_NET_XML[..3000].lines().count();
    assert_has(
        &m,
        &[
            "intersection.net.xml",
            &format!("line {lines}"),
            "ends in the middle",
        ],
    );
}

#[test]
fn two_movements_on_one_lane_and_route_are_an_error() {
    let m = scenario_err(|t| {
        t.replace(
            "EBR = { from = \"W2C\", to = \"C2S\", lanes = [0] }",
            "EBR = { from = \"W2C\", to = \"C2S\", lanes = [0] }\nEBX = { from = \"W2C\", to = \"C2E\", lanes = [2] }",
        )
    });
    assert_has(
        &m,
        &[
            "my.toml",
            "movements.EBX.lanes",
            "lane `W2C_2` towards `C2E` is already movement `EBT`'s",
        ],
    );
}

#[test]
fn suspicious_but_legal_scenarios_are_warned_about_by_element() {
    assert!(Scenario::default_scenario().warnings.is_empty());
    // everything green at once: the through movements cross each other and the left turns
    let s = scenario_with(
        |t| t.replace("green = \"rrrGGGrrrrGGGr\"", "green = \"GGGGGGGGGGGGGG\""),
        |n| n.to_string(),
    )
    .unwrap();
    assert_eq!(s.warnings.len(), 1, "{:?}", s.warnings);
    assert_has(
        &s.warnings[0],
        &[
            "my.toml",
            "phases[0] `east-west through + right`",
            "paths cross",
            "1 (N2C_0 → C2S) and 4 (E2C_1 → C2W)",
            "separate phases",
        ],
    );
    // the east-west left turns never green; no yellow
    let s = scenario_with(
        |t| {
            t.replace("green = \"rrrrrrGrrrrrrG\"", "green = \"rrrrrrGrrrrrrr\"")
                .replace("yellow_s = 3", "yellow_s = 0")
        },
        |n| n.to_string(),
    )
    .unwrap();
    assert_eq!(s.warnings.len(), 2, "{:?}", s.warnings);
    assert_has(
        &s.warnings[0],
        &[
            "my.toml",
            "movements.EBL never gets a green",
            "link 13 (W2C_3 → C2N)",
        ],
    );
    assert_has(&s.warnings[1], &["my.toml", "`yellow_s`", "0 s"]);
}
