//! Readings on request: an engine started without waiting times and detectors simulates the
//! same day, step for step, and reports those readings as absent instead of as numbers.

mod common;

use common::{setup, signal_at};
use greentime_engine::{Departures, Engine, EngineConfig};
use greentime_scenario::{Day, DaySpec, Demand, Scenario};
use greentime_simulator::{Sensors, Simulator};

/// Two hours from 07:00, the morning peak of the default week.
const START_S: u32 = 7 * 3600;
const HORIZON_S: u32 = 9 * 3600;

fn engine(s: &Scenario, d: &Demand, sensors: Sensors) -> Engine {
    Engine::new(
        s,
        Departures::Poisson(d.clone()),
        EngineConfig {
            seed: 4,
            sensors,
            ..EngineConfig::default()
        },
    )
}

#[test]
fn readings_left_out_change_nothing_else() {
    let (s, d) = setup(DaySpec::AverageWeekday, 1.0);
    let mut all = engine(&s, &d, Sensors::ALL);
    let mut bare = engine(&s, &d, Sensors::default());
    assert_eq!(all.sensors(), Sensors::ALL);
    // the counts and downstream occupancies cost nothing and are always kept
    assert_eq!(
        bare.sensors(),
        Sensors {
            counts: true,
            outgoing: true,
            ..Sensors::default()
        }
    );
    let (mut waited, mut detected, mut halted) = (false, false, 0u64);
    for t in 0..HORIZON_S {
        all.set_signal(signal_at(&s, t)).unwrap();
        bare.set_signal(signal_at(&s, t)).unwrap();
        let (a, b) = (all.step().unwrap(), bare.step().unwrap());
        assert_eq!(a, b, "step {t}");
        halted += u64::from(a.halting);
        for (ra, rb) in all.readings().iter().zip(bare.readings()) {
            assert_eq!(
                (ra.halting, ra.vehicles, ra.crossed),
                (rb.halting, rb.vehicles, rb.crossed),
                "step {t}"
            );
            assert!(ra.waiting_s.is_finite() && ra.since_detection_s.is_finite());
            assert!(rb.waiting_s.is_nan() && rb.since_detection_s.is_nan());
            waited |= ra.waiting_s > 0.0;
            detected |= t >= START_S && ra.since_detection_s == 0.0;
        }
        let occupancy =
            |e: &Engine| -> Vec<u32> { e.outgoing_readings().iter().map(|r| r.vehicles).collect() };
        assert_eq!(occupancy(&all), occupancy(&bare), "step {t}");
    }
    // the readings compared were not trivially empty
    assert!(waited && detected && halted > 10_000, "halting {halted}");
    let (ta, tb) = (all.finish().unwrap(), bare.finish().unwrap());
    assert!(ta.arrived > 5_000, "{ta:?}");
    assert_eq!(
        (ta.arrived, ta.co2_mg, ta.fuel_mg),
        (tb.arrived, tb.co2_mg, tb.fuel_mg)
    );
}

/// The step compiled for x86-64-v3 (chosen at run time when the CPU has it) and the portable
/// one give the same bits: Rust fuses no multiply and add on its own.
#[test]
fn both_builds_of_the_step_agree() {
    let (s, d) = setup(DaySpec::One(Day::Fri), 1.15);
    let mut fast = engine(&s, &d, Sensors::ALL);
    let mut portable = engine(&s, &d, Sensors::ALL);
    portable.use_portable_code();
    assert!(!portable.uses_x86_64_v3());
    if !fast.uses_x86_64_v3() {
        eprintln!("this CPU lacks x86-64-v3: both engines run the portable code");
    }
    for t in 0..HORIZON_S {
        fast.set_signal(signal_at(&s, t)).unwrap();
        portable.set_signal(signal_at(&s, t)).unwrap();
        assert_eq!(fast.step().unwrap(), portable.step().unwrap(), "step {t}");
        for (a, b) in fast.readings().iter().zip(portable.readings()) {
            assert_eq!(
                (a.waiting_s.to_bits(), a.since_detection_s.to_bits()),
                (b.waiting_s.to_bits(), b.since_detection_s.to_bits()),
                "step {t}"
            );
        }
    }
    let (a, b) = (fast.finish().unwrap(), portable.finish().unwrap());
    assert!(a.arrived > 4_000, "{a:?}");
    assert_eq!(
        (a.arrived, a.co2_mg.to_bits(), a.fuel_mg.to_bits()),
        (b.arrived, b.co2_mg.to_bits(), b.fuel_mg.to_bits())
    );
}
