//! The SUMO backend against real SUMO: the same simulation as `sumo` standalone, clean failure
//! when SUMO dies, and a clear error for a wrong binary.

use std::path::Path;
use std::process::Command;

use greentime_scenario::{ArrivalStream, Counts, DaySpec, Demand, Scenario, VehicleType};
use greentime_simulator::{SimError, Simulator};
use greentime_sumo::reaper::QUIET_ARGS;
use greentime_sumo::standalone::{RunOptions, run};
use greentime_sumo::{Routes, SignalProgram, SumoOptions, SumoSim, export_scenario, find_sumo};

const HORIZON_S: u32 = 2 * 3600;

fn demand(s: &Scenario) -> Demand {
    let counts = Counts::default_counts(s);
    // the morning peak, so that queues form
    let mut p = counts.profile(DaySpec::AverageWeekday, || 0).unwrap();
    p.intervals.retain(|iv| iv.start_s >= 6 * 3600);
    for iv in &mut p.intervals {
        iv.start_s -= 6 * 3600;
        iv.end_s -= 6 * 3600;
    }
    Demand::new(s, &p, 1.0).unwrap()
}

/// Vehicles inserted by the end, from SUMO's `--summary-output`.
fn standalone_inserted(summary: &Path) -> u64 {
    let text = std::fs::read_to_string(summary).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    let last = doc
        .root_element()
        .children()
        .rfind(|n| n.has_tag_name("step"))
        .unwrap();
    last.attribute("inserted").unwrap().parse().unwrap()
}

/// Runs `program` on `sim` for `horizon_s` steps: vehicles departed, halting count per step.
fn drive(sim: &mut SumoSim, program: &SignalProgram, horizon_s: u32) -> (u64, Vec<u32>) {
    let (mut departed, mut halting) = (0u64, Vec::new());
    for t in 0..horizon_s {
        sim.set_signal(program.state_at(t)).unwrap();
        let stats = sim.step().unwrap();
        departed += u64::from(stats.departed);
        halting.push(stats.halting);
    }
    (departed, halting)
}

#[test]
fn backend_equals_sumo_standalone() {
    let sumo = find_sumo(None).unwrap_or_else(|e| panic!("this test needs SUMO: {e}"));
    let s = Scenario::default_scenario();
    let d = demand(&s);
    let seed = 7;
    let program = SignalProgram::fixed_time(&s.signal, 30);

    // the backend, driven step by step with the fixed-time plan's states
    let opts = SumoOptions {
        seed,
        horizon_s: HORIZON_S,
        ..SumoOptions::default()
    };
    let mut sim = SumoSim::launch(&s, &d, &opts).unwrap();
    if std::thread::available_parallelism().map_or(1, usize::from) > 1 {
        assert!(
            sim.shared_cpu().is_some(),
            "SUMO and its driver share a core"
        );
    }
    let (departed, per_step) = drive(&mut sim, &program, HORIZON_S);
    let emissions = sim.finish().unwrap();
    let halting: u64 = per_step.iter().map(|&h| u64::from(h)).sum();

    // sumo standalone on the exported scenario: same routes, the plan as a static program
    let dir = tempfile::tempdir().unwrap();
    let arrivals = ArrivalStream::new(d.clone(), seed).collect(HORIZON_S);
    let exported = export_scenario(
        dir.path(),
        &s,
        Routes::Arrivals(&d, &arrivals),
        &VehicleType::default(),
        Some(&program),
        HORIZON_S,
    )
    .unwrap();
    let summary = dir.path().join("summary.xml");
    let status = Command::new(&sumo)
        .arg("-c")
        .arg(&exported.config)
        .args(["--seed", &seed.to_string(), "--end", &HORIZON_S.to_string()])
        .args(QUIET_ARGS)
        .arg("--summary-output")
        .arg(&summary)
        .status()
        .unwrap();
    assert!(status.success());
    let sa_per_step = greentime_sumo::standalone::read_summary_halting(&summary).unwrap();
    let sa_inserted = standalone_inserted(&summary);
    assert!(departed > 1500, "a busy two hours: {departed}");
    assert!(
        halting > 10_000,
        "queues formed: {halting} halting vehicle-steps"
    );
    assert_eq!(departed, sa_inserted, "throughput");
    // the network's halting count of every step: controlled lanes plus the rest of the network
    assert_eq!(per_step.len(), sa_per_step.len());
    for (t, (a, b)) in per_step.iter().zip(&sa_per_step).enumerate() {
        assert_eq!(a, b, "halting vehicles after step {t}");
    }
    assert!(emissions.arrived > 1000 && emissions.co2_mg > 0.0);

    // and the standalone runner (tripinfo) agrees on the emissions of the arrived vehicles
    let out = run(
        &sumo,
        &exported,
        &RunOptions {
            seed,
            end_s: HORIZON_S,
            fcd: false,
            tripinfo: true,
        },
    )
    .unwrap();
    let (n, co2, _fuel) =
        greentime_sumo::standalone::read_tripinfo_emissions(&out.tripinfo.unwrap()).unwrap();
    assert_eq!(n, emissions.arrived);
    assert!(
        (co2 - emissions.co2_mg).abs() < 1e-6 * co2,
        "{co2} vs {}",
        emissions.co2_mg
    );
}

#[test]
fn killed_sumo_gives_an_error_and_no_leftover_process() {
    let s = Scenario::default_scenario();
    let d = demand(&s);
    let dir = tempfile::tempdir().unwrap();
    let opts = SumoOptions {
        seed: 1,
        horizon_s: 600,
        keep_dir: Some(dir.path().to_path_buf()),
        ..SumoOptions::default()
    };
    let mut sim = SumoSim::launch(&s, &d, &opts).unwrap();
    for _ in 0..20 {
        sim.step().unwrap();
    }
    let pid = sim.pid();
    Command::new("kill")
        .args(["-9", &pid.to_string()])
        .status()
        .unwrap();
    let e: SimError = (0..5)
        .find_map(|_| sim.step().err())
        .expect("stepping a killed SUMO fails");
    let m = e.to_string();
    assert!(m.contains("SUMO backend at t = 20 s"), "{m}");
    assert!(
        m.to_lowercase().contains("closed") || m.contains("signal: 9"),
        "{m}"
    );
    // the cause is kept: the connection is gone (not a command SUMO refused)
    match &e {
        SimError::Stopped {
            cause: Some(cause), ..
        } => assert!(matches!(**cause, SimError::Connection(_)), "{cause:?}"),
        other => panic!("{other:?}"),
    }
    drop(sim);
    // the killed child was reaped: no zombie or live sumo with this pid
    let alive = Path::new(&format!("/proc/{pid}")).exists();
    assert!(!alive, "sumo {pid} left behind");
}

#[test]
fn wrong_sumo_bin_names_the_fix() {
    let s = Scenario::default_scenario();
    let d = demand(&s);
    let opts = SumoOptions {
        sumo_bin: Some("/nonexistent/sumo".into()),
        ..SumoOptions::default()
    };
    let m = SumoSim::launch(&s, &d, &opts)
        .err()
        .expect("no such binary")
        .to_string();
    assert!(m.contains("/nonexistent/sumo"), "{m}");
    assert!(m.contains("pip install eclipse-sumo==1.28.0"), "{m}");
}

#[test]
fn waiting_times_and_crossings_are_read_only_on_request() {
    let s = Scenario::default_scenario();
    let d = demand(&s);
    let program = SignalProgram::fixed_time(&s.signal, 30);
    let horizon_s = 900;
    let run = |sensors: greentime_simulator::Sensors| {
        let opts = SumoOptions {
            seed: 3,
            horizon_s,
            sensors,
            ..SumoOptions::default()
        };
        let mut sim = SumoSim::launch(&s, &d, &opts).unwrap();
        assert_eq!(sim.sensors(), sensors);
        let (departed, halting) = drive(&mut sim, &program, horizon_s);
        let readings = sim.readings().to_vec();
        sim.finish().unwrap();
        (departed, halting, readings)
    };
    let basic = run(greentime_simulator::Sensors::default());
    let full = run(greentime_simulator::Sensors {
        waiting: true,
        counts: true,
        ..Default::default()
    });
    // the same simulation either way
    assert_eq!(basic.0, full.0);
    assert_eq!(basic.1, full.1);
    assert!(basic.0 > 200, "{} departed", basic.0);
    for r in &basic.2 {
        assert!(r.waiting_s.is_nan(), "{r:?}");
        assert_eq!((r.vehicles, r.crossed), (0, 0));
    }
    assert!(
        full.2
            .iter()
            .all(|r| r.waiting_s.is_finite() && r.waiting_s >= 0.0)
    );
    assert!(
        full.2.iter().any(|r| r.waiting_s > 0.0),
        "queues wait at red"
    );
    // every vehicle inserted on a controlled lane is still on it or has crossed its stop line
    let on_lanes: u64 = full.2.iter().map(|r| u64::from(r.vehicles)).sum();
    let crossed: u64 = full.2.iter().map(|r| r.crossed).sum();
    assert!(crossed > 150, "{crossed}");
    assert_eq!(crossed + on_lanes, full.0);
}

#[test]
fn a_sumo_that_never_listens_is_stopped_at_the_start_up_limit_it_reports() {
    let s = Scenario::default_scenario();
    let d = demand(&s);
    let dir = tempfile::tempdir().unwrap();
    let fake = dir.path().join("sumo");
    let pid_file = dir.path().join("pid");
    // answers the version check, then loads forever
    std::fs::write(
        &fake,
        format!(
            "#!/bin/sh\nif [ \"$1\" = --version ]; then echo 'Eclipse SUMO sumo 1.28.0'; exit 0; fi\necho $$ > {}\necho 'Loading net-file from ...' >&2\nexec sleep 60\n",
            pid_file.display()
        ),
    )
    .unwrap();
    use std::os::unix::fs::PermissionsExt as _;
    std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
    let opts = SumoOptions {
        sumo_bin: Some(fake.clone()),
        horizon_s: 60,
        start_timeout: Some(std::time::Duration::from_millis(1500)),
        ..SumoOptions::default()
    };
    let t = std::time::Instant::now();
    let m = SumoSim::launch(&s, &d, &opts)
        .err()
        .expect("never connects")
        .to_string();
    let took = t.elapsed().as_secs_f64();
    // one limit for the whole start-up, not one per attempt, and the message says how long
    assert!((1.4..3.0).contains(&took), "{took} s: {m}");
    assert!(
        m.contains("did not accept a TraCI connection within 1.") && m.contains("limit is 1.5 s"),
        "{m}"
    );
    assert!(m.contains("Loading net-file"), "what sumo said: {m}");
    let pid = std::fs::read_to_string(&pid_file).unwrap();
    let alive = Path::new(&format!("/proc/{}", pid.trim())).exists();
    assert!(!alive, "the stuck sumo {pid} was stopped");
}

#[test]
fn sumo_s_error_is_reported_once() {
    // a net whose traffic-light program is gone (the scenario reader refuses such a net; here it
    // is removed after loading): SUMO fails on every link of the light
    let mut s = Scenario::default_scenario();
    let (a, b) = (
        s.net_xml.find("    <tlLogic").unwrap(),
        s.net_xml.find("</tlLogic>").unwrap(),
    );
    s.net_xml = format!(
        "{}{}",
        &s.net_xml[..a],
        &s.net_xml[b + "</tlLogic>".len()..]
    );
    let d = demand(&s);
    let opts = SumoOptions {
        horizon_s: 60,
        ..SumoOptions::default()
    };
    let m = match SumoSim::launch(&s, &d, &opts) {
        Err(e) => e.to_string(),
        Ok(mut sim) => sim
            .step()
            .expect_err("SUMO cannot run this net")
            .to_string(),
    };
    assert_eq!(m.matches("is not known").count(), 1, "{m}");
}
