//! `scenario init`: a scenario file from a SUMO net's own signal program, and the file's text.
//!
//! The program's cycle is cut into green phases: a phase is a state with a green link (`G`
//! or `g`) and no yellow; the states that follow it up to the next green (yellows, all-reds,
//! overlaps with some links still green) are its transition, kept state by state. A cycle
//! that opens with a transition is rotated so that the plan starts at its first green, and the
//! offset moves with it, so the plan runs the program's exact timeline.

use std::fmt::Write as _;

use crate::error::ScenarioError;
use crate::file::{PhaseFile, ScenarioFile};
use crate::net::Net;
use crate::plan::{Stage, defaults};
use crate::scenario::{MIN_DETECTOR_CLEARANCE_M, derive_movements};
use crate::tls::TlProgram;

/// Whether a program state starts a green phase.
fn is_green(state: &str) -> bool {
    state.contains(['G', 'g']) && !state.contains('y')
}

/// The program SUMO runs for traffic light `tls`: the last `<tlLogic>` loaded for it.
pub fn active_program<'a>(net: &'a Net, tls: &str) -> Option<&'a TlProgram> {
    net.programs.iter().rev().find(|p| p.id == tls)
}

/// A whole number of seconds, or an error naming the element.
fn whole_s(x: f64, what: &str, origin: &str, line: usize) -> Result<u32, ScenarioError> {
    if x.fract() != 0.0 || x > f64::from(u32::MAX) {
        return Err(ScenarioError::Net {
            path: origin.to_string(),
            line: Some(line),
            message: format!(
                "{what} of {x} s is not a whole number of seconds; greentime steps 1 s at a time (round it in the net, or run SUMO directly)"
            ),
        });
    }
    Ok(x as u32)
}

/// The scenario file for traffic light `tls` of `net`, from its active program; `net_path`
/// is written as the file's `net` (relative to where the scenario file will be).
pub fn scenario_from_net(
    net: &Net,
    net_origin: &str,
    net_path: &str,
    tls: &str,
) -> Result<ScenarioFile, ScenarioError> {
    let err = |message: String| ScenarioError::Net {
        path: net_origin.to_string(),
        line: None,
        message,
    };
    let known: Vec<&str> = net
        .traffic_lights
        .iter()
        .map(|(id, _)| id.as_str())
        .collect();
    if !known.contains(&tls) {
        return Err(ScenarioError::Option {
            option: "--tls".into(),
            message: format!(
                "`{tls}` is not a traffic light of {net_origin} (no connection names it); it has: {}",
                if known.is_empty() {
                    "none".to_string()
                } else {
                    known.join(", ")
                }
            ),
        });
    }
    let program = active_program(net, tls).ok_or_else(|| {
        err(format!(
            "traffic light `{tls}` has no <tlLogic>; expected its signal program in the net (netconvert writes one unless told not to)"
        ))
    })?;
    let first = program
        .phases
        .iter()
        .position(|p| is_green(&p.state))
        .ok_or_else(|| ScenarioError::Net {
            path: net_origin.to_string(),
            line: Some(program.line),
            message: format!(
                "the program of traffic light `{tls}` has no green state (a state with G or g and no y); expected at least one green phase"
            ),
        })?;
    let n = program.phases.len();
    let mut lead_s = 0;
    for p in &program.phases[..first] {
        lead_s += whole_s(p.duration_s, "a phase duration", net_origin, p.line)?;
    }
    let offset = whole_s(
        program.offset_s.abs(),
        "the offset",
        net_origin,
        program.line,
    )?;
    let offset_s = i64::from(offset) * program.offset_s.signum() as i64 + i64::from(lead_s);
    let mut phases: Vec<PhaseFile> = Vec::new();
    for k in 0..n {
        let p = &program.phases[(first + k) % n];
        let duration_s = whole_s(p.duration_s, "a phase duration", net_origin, p.line)?;
        if is_green(&p.state) {
            let bound = |x: Option<f64>, what: &str| -> Result<Option<u32>, ScenarioError> {
                x.map(|v| whole_s(v, what, net_origin, p.line)).transpose()
            };
            let min = bound(p.min_dur_s, "minDur")?
                .unwrap_or(defaults::MIN_GREEN_S.min(duration_s))
                .clamp(1, duration_s.max(1));
            let max = bound(p.max_dur_s, "maxDur")?
                .unwrap_or(defaults::MAX_GREEN_S.max(duration_s))
                .max(duration_s);
            phases.push(PhaseFile {
                name: p
                    .name
                    .clone()
                    .unwrap_or_else(|| format!("phase {}", (first + k) % n)),
                green: p.state.clone(),
                yellow: None,
                yellow_s: None,
                all_red_s: None,
                transitions: Some(Vec::new()),
                min_green_s: Some(min),
                max_green_s: Some(max),
                green_s: Some(duration_s.max(1)),
            });
        } else if duration_s > 0 {
            let last = phases.last_mut().expect("the plan starts at a green");
            last.transitions.get_or_insert_with(Vec::new).push(Stage {
                state: p.state.clone(),
                duration_s,
            });
        }
    }
    let mut links: Vec<(usize, usize, usize)> = net
        .connections
        .iter()
        .filter_map(|c| match &c.tl {
            Some((t, ix)) if t == tls => Some((*ix, c.from, c.to)),
            _ => None,
        })
        .collect();
    links.sort();
    // one detector gap (in tenths of a second, the usual 2 s where it fits) that puts every
    // controlled lane's loop at least the clearance from both of the lane's ends
    let (mut lo, mut hi) = (0.0f64, f64::INFINITY);
    for &(_, from, _) in &links {
        let lane = &net.lanes[from];
        if lane.length_m < 2.0 * MIN_DETECTOR_CLEARANCE_M {
            return Err(err(format!(
                "lane `{}` is {:.1} m long; greentime places an upstream detector at least {MIN_DETECTOR_CLEARANCE_M} m from both ends of each controlled lane, so it needs {:.0} m; lengthen the approach in the net",
                lane.id,
                lane.length_m,
                2.0 * MIN_DETECTOR_CLEARANCE_M
            )));
        }
        lo = lo.max((MIN_DETECTOR_CLEARANCE_M / lane.speed_mps * 10.0).ceil() / 10.0);
        hi = hi.min(
            ((lane.length_m - MIN_DETECTOR_CLEARANCE_M) / lane.speed_mps * 10.0).floor() / 10.0,
        );
    }
    if lo > hi {
        return Err(err(format!(
            "no one detector gap (seconds of travel before the stop line) puts every controlled lane's detector {MIN_DETECTOR_CLEARANCE_M} m from both of its ends: the lanes need between {lo} s and {hi} s; write detector_gap_s into the scenario file by hand after making the approaches longer"
        )));
    }
    let gap_s = defaults::DETECTOR_GAP_S.clamp(lo, hi);
    let (lo, hi) = (
        phases
            .iter()
            .filter_map(|p| p.min_green_s)
            .min()
            .unwrap_or(defaults::MIN_GREEN_S),
        phases
            .iter()
            .filter_map(|p| p.max_green_s)
            .max()
            .unwrap_or(defaults::MAX_GREEN_S),
    );
    Ok(ScenarioFile {
        name: tls.to_string(),
        net: net_path.to_string(),
        traffic_light: tls.to_string(),
        yellow_s: defaults::YELLOW_S,
        all_red_s: defaults::ALL_RED_S,
        min_green_s: lo,
        max_green_s: hi,
        fixed_green_s: defaults::FIXED_GREEN_S.clamp(lo, hi),
        offset_s,
        detector_gap_s: gap_s,
        phases,
        movements: derive_movements(net, &links),
    })
}

/// A TOML basic string.
fn quote(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if c.is_control() => {
                let _ = write!(out, "\\u{:04X}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// A TOML key: bare when it can be.
fn key(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        s.to_string()
    } else {
        quote(s)
    }
}

/// The scenario file's text, with a comment table of the traffic light's links.
pub fn scenario_toml(file: &ScenarioFile, net: &Net, source: &str) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "# greentime scenario, written by `greentime scenario init` from {source}."
    );
    let _ = writeln!(
        t,
        "# Every key is documented in docs/scenario.md. Phase states have one character per link"
    );
    let _ = writeln!(
        t,
        "# index of the traffic light (G protected green, g permissive green, y yellow, r red)."
    );
    let _ = writeln!(t, "name = {}", quote(&file.name));
    let _ = writeln!(t, "net = {}", quote(&file.net));
    let _ = writeln!(t, "traffic_light = {}", quote(&file.traffic_light));
    let _ = writeln!(
        t,
        "# bounds of the greens controllers choose, and the fixed-time controller's green, s"
    );
    let _ = writeln!(t, "min_green_s = {}", file.min_green_s);
    let _ = writeln!(t, "max_green_s = {}", file.max_green_s);
    let _ = writeln!(t, "fixed_green_s = {}", file.fixed_green_s);
    let _ = writeln!(
        t,
        "# yellow and all-red of phases without their own transitions, s"
    );
    let _ = writeln!(t, "yellow_s = {}", file.yellow_s);
    let _ = writeln!(t, "all_red_s = {}", file.all_red_s);
    if file.offset_s != 0 {
        let _ = writeln!(t, "# the program's time shift (SUMO's offset), s");
        let _ = writeln!(t, "offset_s = {}", file.offset_s);
    }
    let _ = writeln!(
        t,
        "# upstream detectors (gap-based control) lie this many seconds of travel before each stop line"
    );
    let _ = writeln!(t, "detector_gap_s = {}", file.detector_gap_s);
    let _ = writeln!(t);
    let _ = writeln!(t, "# link index: incoming lane > outgoing lane (direction)");
    let mut links: Vec<(usize, String)> = net
        .connections
        .iter()
        .filter_map(|c| match &c.tl {
            Some((tl, ix)) if *tl == file.traffic_light => Some((
                *ix,
                format!(
                    "{} > {} ({})",
                    net.lanes[c.from].id, net.lanes[c.to].id, c.dir
                ),
            )),
            _ => None,
        })
        .collect();
    links.sort();
    for (ix, text) in &links {
        let _ = writeln!(t, "#   {ix:>3}  {text}");
    }
    for p in &file.phases {
        let _ = writeln!(t);
        let _ = writeln!(t, "[[phases]]");
        let _ = writeln!(t, "name = {}", quote(&p.name));
        let _ = writeln!(t, "green = {}", quote(&p.green));
        let opt = |t: &mut String, k: &str, v: Option<u32>| {
            if let Some(v) = v {
                let _ = writeln!(t, "{k} = {v}");
            }
        };
        opt(&mut t, "green_s", p.green_s);
        opt(&mut t, "min_green_s", p.min_green_s);
        opt(&mut t, "max_green_s", p.max_green_s);
        if let Some(y) = &p.yellow {
            let _ = writeln!(t, "yellow = {}", quote(y));
        }
        opt(&mut t, "yellow_s", p.yellow_s);
        opt(&mut t, "all_red_s", p.all_red_s);
        if let Some(list) = &p.transitions {
            let items: Vec<String> = list
                .iter()
                .map(|s| {
                    format!(
                        "{{ state = {}, duration_s = {} }}",
                        quote(&s.state),
                        s.duration_s
                    )
                })
                .collect();
            let _ = writeln!(t, "transitions = [{}]", items.join(", "));
        }
    }
    if !file.movements.is_empty() {
        let _ = writeln!(t);
        let _ = writeln!(
            t,
            "# movement (a counts-file column) -> from edge, to edge, lanes of the from edge it uses"
        );
        let _ = writeln!(t, "[movements]");
        for (name, m) in &file.movements {
            let lanes: Vec<String> = m.lanes.iter().map(|l| l.to_string()).collect();
            let _ = writeln!(
                t,
                "{} = {{ from = {}, to = {}, lanes = [{}] }}",
                key(name),
                quote(&m.from),
                quote(&m.to),
                lanes.join(", ")
            );
        }
    }
    t
}
