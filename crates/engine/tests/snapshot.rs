//! Snapshots: a restored engine continues bit for bit as the original did, and a resampled
//! future differs from the true one while keeping its rates.

mod common;

use common::{setup, signal_at};
use greentime_engine::{Departures, Engine, EngineConfig};
use greentime_scenario::{DaySpec, Scenario};
use greentime_simulator::Simulator;

/// Everything observable after each step from `engine`'s time to `end_s`: the step's stats, the
/// readings, every vehicle's lane, position and speed (as bits), and the final totals.
fn trace(s: &Scenario, engine: &mut Engine, end_s: u32) -> (Vec<String>, String) {
    let mut out = Vec::new();
    while engine.time_s() < end_s {
        let t = engine.time_s();
        engine.set_signal(signal_at(s, t)).unwrap();
        let stats = engine.step().unwrap();
        let mut line = format!("{t} {stats:?} {:?}", engine.readings());
        for v in engine.vehicle_states() {
            line += &format!(
                " {}:{}:{:x}:{:x}",
                v.name,
                v.lane,
                v.pos_m.to_bits(),
                v.speed_mps.to_bits()
            );
        }
        out.push(line);
    }
    (out, format!("{:?}", engine.finish().unwrap()))
}

#[test]
fn restore_continues_bit_identically() {
    let (s, d) = setup(DaySpec::AverageWeekday, 1.0);
    let mut engine = Engine::new(
        &s,
        Departures::Poisson(d),
        EngineConfig {
            seed: 3,
            ..EngineConfig::default()
        },
    );
    // into the morning peak, with queues, backlogs and pending arrivals
    while engine.time_s() < 8 * 3600 {
        let t = engine.time_s();
        engine.set_signal(signal_at(&s, t)).unwrap();
        engine.step().unwrap();
    }
    let snapshot = engine.snapshot();
    assert_eq!(snapshot.time_s(), 8 * 3600);
    let mut copy = engine.clone();
    let end_s = 8 * 3600 + 1800;
    let (first, first_totals) = trace(&s, &mut engine, end_s);
    assert!(first.iter().any(|l| l.contains("halting: 2")), "queues");

    // the restored engine repeats the half hour exactly, and so does a clone taken earlier
    engine.restore(&snapshot);
    assert_eq!(engine.time_s(), 8 * 3600);
    let (again, again_totals) = trace(&s, &mut engine, end_s);
    assert_eq!(first.len(), 1800);
    assert_eq!(first, again);
    assert_eq!(first_totals, again_totals);
    let (cloned, cloned_totals) = trace(&s, &mut copy, end_s);
    assert_eq!(first, cloned);
    assert_eq!(first_totals, cloned_totals);

    // a resampled future is another future: same vehicles now, other arrivals later
    engine.restore(&snapshot);
    engine.resample_future(99);
    let (other, _) = trace(&s, &mut engine, end_s);
    assert_eq!(first[0].split(' ').next(), other[0].split(' ').next());
    let differing = first.iter().zip(&other).filter(|(a, b)| a != b).count();
    assert!(differing > 1000, "only {differing} of 1800 steps differ");
}

#[test]
fn resampled_arrivals_keep_the_rates() {
    let (s, d) = setup(DaySpec::AverageWeekday, 1.0);
    let config = EngineConfig {
        seed: 1,
        ..EngineConfig::default()
    };
    let departed = |engine: &mut Engine| {
        let mut n = 0u64;
        while engine.time_s() < 10 * 3600 {
            let t = engine.time_s();
            engine.set_signal(signal_at(&s, t)).unwrap();
            n += u64::from(engine.step().unwrap().departed);
        }
        n
    };
    let mut base = Engine::new(&s, Departures::Poisson(d.clone()), config);
    while base.time_s() < 6 * 3600 {
        let t = base.time_s();
        base.set_signal(signal_at(&s, t)).unwrap();
        base.step().unwrap();
    }
    // four hours of arrivals, resampled 8 times: the mean stays within 3% of the true count
    // (each count is ~Poisson with thousands of vehicles, so one draw is within ~2%)
    let truth = departed(&mut base.clone()) as f64;
    let mut sum = 0.0;
    let mut seen = std::collections::HashSet::new();
    for k in 0..8 {
        let mut e = base.clone();
        e.resample_future(1000 + k);
        let n = departed(&mut e);
        seen.insert(n);
        sum += n as f64;
    }
    let mean = sum / 8.0;
    assert!(seen.len() > 4, "resampled futures repeat: {seen:?}");
    assert!(
        (mean / truth - 1.0).abs() < 0.03,
        "resampled mean {mean} vs true {truth}"
    );
}
