//! Setup and checks shared by the engine's integration tests: the default scenario's demand, a
//! plain signal cycle, and the vehicle-step comparison against SUMO's `--fcd-output`.
#![allow(dead_code)]

use std::collections::HashMap;
use std::path::Path;

use greentime_engine::Engine;
use greentime_scenario::{Counts, DaySpec, Demand, Scenario};
use greentime_simulator::{RunTotals, Simulator};
use greentime_sumo::read_tripinfo_emissions;
use greentime_sumo::standalone::FcdRecord;

/// The default scenario with the demand of `day` × `scale`.
pub fn setup(day: DaySpec, scale: f64) -> (Scenario, Demand) {
    let s = Scenario::default_scenario();
    let profile = Counts::default_counts(&s).profile(day, || 0).unwrap();
    let d = Demand::new(&s, &profile, scale).unwrap();
    (s, d)
}

/// A 30-s green, 3-s yellow cycle through the scenario's phases.
pub fn signal_at(s: &Scenario, t: u32) -> &str {
    let phases = &s.signal.phases;
    let (green, yellow) = (30, phases[0].transition_s());
    let in_cycle = t % ((green + yellow) * phases.len() as u32);
    let phase = &phases[(in_cycle / (green + yellow)) as usize];
    if in_cycle % (green + yellow) < green {
        &phase.green
    } else {
        phase.yellow()
    }
}

/// (second, vehicle) → (lane id, position m, speed m/s).
pub type Rows = HashMap<(u32, String), (String, f64, f64)>;

/// SUMO's fcd records by (second, vehicle). SUMO writes no rows for the `--end` step itself.
pub fn sumo_rows(fcd: Vec<FcdRecord>) -> Rows {
    fcd.into_iter()
        .map(|r| {
            (
                (r.time_s.round() as u32, r.id),
                (r.lane, r.pos_m, r.speed_mps),
            )
        })
        .collect()
}

/// Runs `engine` for the seconds `from_s..end_s` under `state_at` and records every vehicle
/// after each step, keyed like [`sumo_rows`].
pub fn native_rows<'a>(
    s: &Scenario,
    engine: &mut Engine,
    from_s: u32,
    end_s: u32,
    state_at: impl Fn(u32) -> &'a str,
) -> Rows {
    let mut rows = HashMap::new();
    for t in from_s..end_s {
        engine.set_signal(state_at(t)).unwrap();
        engine.step().unwrap();
        for v in engine.vehicle_states() {
            rows.insert(
                (t, v.name),
                (s.net.lanes[v.lane].id.clone(), v.pos_m, v.speed_mps),
            );
        }
    }
    rows
}

/// With `GREENTIME_DEBUG_VEH=id,id,…`, prints those vehicles' rows on both sides, second by
/// second over `from_s..end_s`, with the signal state.
pub fn print_debug_vehicles<'a>(
    sumo: &Rows,
    native: &Rows,
    from_s: u32,
    end_s: u32,
    state_at: impl Fn(u32) -> &'a str,
    describe: impl Fn(&str) -> String,
) {
    let Ok(ids) = std::env::var("GREENTIME_DEBUG_VEH") else {
        return;
    };
    for id in ids.split(',') {
        eprintln!("{id}: {}", describe(id));
        for t in from_s..end_s {
            let k = (t, id.to_string());
            if sumo.contains_key(&k) || native.contains_key(&k) {
                eprintln!(
                    "{t} sumo {:?} native {:?} signal {}",
                    sumo.get(&k),
                    native.get(&k),
                    state_at(t)
                );
            }
        }
    }
}

/// Every vehicle-step of SUMO's on the same lane within 1e-6 (position and speed) natively, and
/// no native vehicle-step before `end_s − 1` that SUMO lacks.
pub fn assert_rows_match(sumo: &Rows, native: &Rows, end_s: u32) {
    let mut worst = (0.0f64, String::new());
    let mut mismatches: Vec<(u32, String)> = Vec::new();
    for (key, (lane, pos, speed)) in sumo {
        match native.get(key) {
            None => mismatches.push((
                key.0,
                format!(
                    "t={} {}: in SUMO on {lane} at {pos}, not in the native engine",
                    key.0, key.1
                ),
            )),
            Some((nl, _, _)) if nl != lane => mismatches.push((
                key.0,
                format!("t={} {}: lane {nl} vs SUMO {lane}", key.0, key.1),
            )),
            Some((_, np, ns)) => {
                let d = (np - pos).abs().max((ns - speed).abs());
                let what = || {
                    format!(
                        "t={} {} on {lane}: pos {np} vs {pos}, speed {ns} vs {speed}",
                        key.0, key.1
                    )
                };
                if d > worst.0 {
                    worst = (d, what());
                }
                if d > 1e-6 {
                    mismatches.push((key.0, what()));
                }
            }
        }
    }
    for key in native.keys() {
        if key.0 < end_s - 1 && !sumo.contains_key(key) {
            mismatches.push((
                key.0,
                format!("t={} {}: in the native engine, not in SUMO", key.0, key.1),
            ));
        }
    }
    mismatches.sort();
    assert!(
        mismatches.is_empty(),
        "{} of {} vehicle-steps differ; first: {:#?}",
        mismatches.len(),
        sumo.len(),
        mismatches
            .iter()
            .take(15)
            .map(|(_, m)| m)
            .collect::<Vec<_>>()
    );
    eprintln!(
        "{} vehicle-steps agree; largest difference {:.2e} ({})",
        sumo.len(),
        worst.0,
        worst.1
    );
}

/// The arrived vehicles' count, CO2 and fuel equal those of SUMO's tripinfo (emissions device)
/// within 1e-6; returns the count.
pub fn assert_emissions_match(totals: &RunTotals, tripinfo: &Path) -> u64 {
    let (arrived, co2_mg, fuel_mg) = read_tripinfo_emissions(tripinfo).unwrap();
    assert_eq!(totals.arrived, arrived, "arrived vehicles");
    assert!(
        (totals.co2_mg / co2_mg - 1.0).abs() < 1e-6,
        "CO2 {} mg vs SUMO {co2_mg} mg",
        totals.co2_mg
    );
    assert!(
        (totals.fuel_mg / fuel_mg - 1.0).abs() < 1e-6,
        "fuel {} mg vs SUMO {fuel_mg} mg",
        totals.fuel_mg
    );
    arrived
}

/// A fixture run on `sumo` and natively, both driving the net's own signal program.
pub struct ProgramRun {
    /// The scenario built from the fixture's net.
    pub scenario: Scenario,
    /// The vehicles both simulators got.
    pub real: greentime_scenario::routes::Realisation,
    /// What the native engine refuses in the route file.
    pub demand_refusals: Vec<greentime_scenario::support::Refusal>,
    /// The net's program, second by second.
    pub program: greentime_sumo::SignalProgram,
    /// SUMO's and the native engine's vehicle-steps.
    pub sumo: Rows,
    /// See `sumo`.
    pub native: Rows,
    /// The native engine after the run.
    pub engine: Engine,
}

impl ProgramRun {
    /// The signal state of second `t`.
    pub fn state_at(&self, t: u32) -> &str {
        self.program.state_at(t)
    }
}

/// Runs `dir`'s `net.net.xml` (traffic light `tl`) with `demand.rou.xml` for `end_s` seconds on
/// `sumo` (`--fcd-output`, full precision) and natively, with the same vehicles; `prepare`
/// may adjust the engine before its first step. Prints the vehicles named in
/// `GREENTIME_DEBUG_VEH`.
pub fn run_on_program(
    dir: &Path,
    tl: &str,
    end_s: u32,
    prepare: impl FnOnce(&Scenario, &mut Engine),
) -> ProgramRun {
    use greentime_engine::{Departures, EngineConfig};
    use greentime_scenario::routes::RouteSet;
    use greentime_sumo::{SignalProgram, find_sumo, read_fcd, realisation_xml};

    let sumo = find_sumo(None).unwrap_or_else(|e| panic!("this test needs SUMO: {e}"));
    let net = dir.join("net.net.xml");
    let (s, _) = Scenario::from_net(&net, tl).unwrap();
    let set = RouteSet::from_files(&[&dir.join("demand.rou.xml")], &s.net, 0).unwrap();
    let real = set.realise(&s.net, 0, 0, end_s).unwrap();
    let demand_refusals = greentime_scenario::support::demand_refusals(&s, &set, &real);

    let tmp = tempfile::tempdir().unwrap();
    let routes = tmp.path().join("routes.rou.xml");
    std::fs::write(&routes, realisation_xml(&real)).unwrap();
    let fcd_path = tmp.path().join("fcd.xml");
    let out = std::process::Command::new(&sumo)
        .arg("-n")
        .arg(&net)
        .arg("-r")
        .arg(&routes)
        .args(["--end", &end_s.to_string()])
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
    let sumo_rows = sumo_rows(read_fcd(&fcd_path).unwrap());

    let program = SignalProgram::program(&s.signal);
    let state_at = |t: u32| program.state_at(t);
    let mut engine = Engine::new(
        &s,
        Departures::Routes(real.clone()),
        EngineConfig::default(),
    );
    prepare(&s, &mut engine);
    let native = native_rows(&s, &mut engine, 0, end_s, state_at);
    print_debug_vehicles(&sumo_rows, &native, 0, end_s, state_at, |id| {
        let d = real.departures.iter().find(|d| d.id == id);
        format!("{:?}", d.map(|d| (d.depart_ms, d.lane, d.pos, d.speed)))
    });
    ProgramRun {
        scenario: s,
        real,
        demand_refusals,
        program,
        sumo: sumo_rows,
        native,
        engine,
    }
}
