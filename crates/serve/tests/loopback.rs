//! The runtime fed in process (no broker): with no faults the field decides exactly as the
//! offline loop; with faults every green stays in bounds and the fallback engages and releases.

use std::time::Duration;

use greentime_control::{Actuated, Controller, FixedTime, GapActuated, MaxPressure};
use greentime_scenario::DaySpec;
use greentime_serve::faults::{FailedLane, Faults, Injector};
use greentime_serve::field::{Direct, FieldRun, run_field};
use greentime_serve::{EnvelopeConfig, Intersection};
use greentime_simulator::Sensors;
use greentime_study::{Backend, Inputs, run_on};

type Make = fn(&Inputs) -> Box<dyn Controller + Send>;

fn inputs(horizon_s: u32) -> Inputs {
    Inputs::default_for("weekday".parse::<DaySpec>().unwrap(), 1.0, horizon_s)
}

fn field(inputs: &Inputs, c: Box<dyn Controller + Send>, faults: Faults, seed: u64) -> FieldRun {
    let engine = inputs.engine(seed, Sensors::ALL).unwrap();
    let x = Intersection::new("c1", &inputs.scenario, c, EnvelopeConfig::default());
    let mut link = Direct::new(x);
    run_field(
        engine,
        &inputs.scenario,
        "c1",
        Injector::new(faults, seed),
        &mut link,
        inputs.horizon_s,
        Duration::from_secs(1),
    )
    .unwrap()
}

fn policy(inputs: &Inputs) -> Box<dyn Controller + Send> {
    let dir = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../policies/weekday-per-second"
    );
    Box::new(greentime_study::evaluate::load_controller(dir.as_ref(), inputs, "ppo").unwrap())
}

#[test]
fn no_faults_decide_as_offline() {
    let inputs = inputs(3 * 3600);
    let makers: Vec<(&str, Make)> = vec![
        ("fixed", |_| Box::new(FixedTime { green_s: 30.0 })),
        ("actuated", |_| {
            Box::new(Actuated {
                threshold_veh: 50.0,
            })
        }),
        ("gap", |_| Box::new(GapActuated::default())),
        ("pressure", |_| {
            Box::new(MaxPressure {
                threshold_veh: 20.0,
            })
        }),
        ("policy", policy),
    ];
    for (name, make) in makers {
        let mut offline = make(&inputs);
        let want = run_on(Backend::Native, None, &inputs, offline.as_mut(), 3).unwrap();
        let got = field(&inputs, make(&inputs), Faults::default(), 3);
        assert_eq!(got.day.greens, want.greens, "{name}: greens");
        let (mut a, mut b) = (got.day.metrics.clone(), want.metrics.clone());
        a.wall_seconds = 0.0;
        b.wall_seconds = 0.0;
        assert_eq!(
            serde_json::to_value(&a).unwrap(),
            serde_json::to_value(&b).unwrap(),
            "{name}: metrics"
        );
        assert_eq!(got.envelope.fallback_green_s, 0, "{name}");
        assert_eq!(got.envelope.rejected_messages, 0, "{name}");
    }
}

#[test]
fn a_faulty_day_keeps_greens_in_bounds_and_falls_back() {
    // the case: 20% loss, 1-s latency and a failed lane (06:00-12:00), a whole day
    let inputs = inputs(86_400);
    let faults = Faults {
        drop: 0.2,
        delay_ms: 1000,
        duplicate: 0.02,
        reorder: 0.02,
        corrupt: 0.02,
        failed: vec!["E2C_1@21600-43200".parse::<FailedLane>().unwrap()],
        ..Faults::default()
    };
    let run = field(&inputs, policy(&inputs), faults, 1);
    let mut clean = policy(&inputs);
    let offline = run_on(Backend::Native, None, &inputs, clean.as_mut(), 1).unwrap();
    let e = &run.envelope;
    let penalty = run.day.metrics.delay_s_per_veh - offline.metrics.delay_s_per_veh;
    eprintln!("{e:?}; delay penalty {penalty:.2} s/veh");
    assert!(penalty.is_finite());
    assert_eq!(run.day.metrics.sim_seconds, 86_400.0);
    assert_eq!(e.greens_out_of_bounds, 0);
    assert!(e.fallback_entries > 0 && e.fallback_releases > 0, "{e:?}");
    assert!(e.greens_gap > 0, "{e:?}");
    assert!(e.rejected_messages > 0, "{e:?}");
    assert!(e.fallback_share > 0.0 && e.fallback_share < 1.0, "{e:?}");
}

/// A link over which no command ever comes (the broker is gone).
struct Silent;

impl greentime_serve::field::Link for Silent {
    fn send(&mut self, _: greentime_serve::schema::Outgoing) -> anyhow::Result<()> {
        Ok(())
    }
    fn command(
        &mut self,
        _: u64,
        _: Duration,
    ) -> anyhow::Result<Option<greentime_serve::schema::Command>> {
        Ok(None)
    }
}

#[test]
fn without_commands_the_cabinet_runs_the_program() {
    let inputs = inputs(3600);
    let engine = inputs.engine(0, Sensors::ALL).unwrap();
    let run = run_field(
        engine,
        &inputs.scenario,
        "c1",
        Injector::new(Faults::default(), 0),
        &mut Silent,
        inputs.horizon_s,
        Duration::ZERO,
    )
    .unwrap();
    let mut program = greentime_control::Program;
    let want = run_on(Backend::Native, None, &inputs, &mut program, 0).unwrap();
    assert_eq!(run.day.greens, want.greens);
    assert!(run.envelope.command_timeouts > 0);
}
