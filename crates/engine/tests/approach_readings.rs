//! The approach readings (moving vehicles by distance to the stop line) of the native engine
//! equal those of the SUMO backend step by step, on a deterministic case (no dawdling, speed
//! factor 1) of the morning peak. Needs `sumo` (the project's setup installs it).

use greentime_engine::{Departures, Engine, EngineConfig};
use greentime_scenario::{Counts, DaySpec, Demand, Scenario, VehicleType};
use greentime_simulator::{APPROACH_BINS, LaneReading, Sensors, Simulator};
use greentime_sumo::{SignalProgram, SumoOptions, SumoSim, find_sumo};

const HORIZON_S: u32 = 900;

/// The morning peak from 07:00 on, so that queues form and discharge.
fn demand(s: &Scenario) -> Demand {
    let counts = Counts::default_counts(s);
    let mut p = counts.profile(DaySpec::AverageWeekday, || 0).unwrap();
    p.intervals.retain(|iv| iv.start_s >= 7 * 3600);
    for iv in &mut p.intervals {
        iv.start_s -= 7 * 3600;
        iv.end_s -= 7 * 3600;
    }
    Demand::new(s, &p, 1.0).unwrap()
}

/// Each step's readings of `sim` driven by `program`.
fn drive(sim: &mut dyn Simulator, program: &SignalProgram) -> Vec<Vec<LaneReading>> {
    (0..HORIZON_S)
        .map(|t| {
            sim.set_signal(program.state_at(t)).unwrap();
            sim.step().unwrap();
            sim.readings().to_vec()
        })
        .collect()
}

#[test]
fn native_and_sumo_read_the_same_approach_bins() {
    find_sumo(None).unwrap_or_else(|e| panic!("this test needs SUMO: {e}"));
    let s = Scenario::default_scenario();
    let d = demand(&s);
    let program = SignalProgram::fixed_time(&s.signal, 30);
    let vtype = VehicleType {
        sigma: 0.0,
        speed_dev: 0.0,
        ..VehicleType::default()
    };
    let sensors = Sensors {
        approach: true,
        ..Sensors::default()
    };
    let seed = 5;
    let mut sumo = SumoSim::launch(
        &s,
        &d,
        &SumoOptions {
            seed,
            horizon_s: HORIZON_S,
            vtype,
            sensors,
            ..SumoOptions::default()
        },
    )
    .unwrap();
    let sumo_steps = drive(&mut sumo, &program);
    sumo.finish().unwrap();
    let mut native = Engine::new(
        &s,
        Departures::Poisson(d.clone()),
        EngineConfig {
            vtype,
            seed,
            sensors,
            ..EngineConfig::default()
        },
    );
    let native_steps = drive(&mut native, &program);

    let mut per_bin = [0u64; APPROACH_BINS];
    for (t, (n, m)) in native_steps.iter().zip(&sumo_steps).enumerate() {
        for (lane, (a, b)) in n.iter().zip(m).enumerate() {
            assert_eq!(
                (a.halting, a.approach_moving),
                (b.halting, b.approach_moving),
                "step {t}, lane {lane}: native vs SUMO"
            );
            for (sum, &k) in per_bin.iter_mut().zip(&a.approach_moving) {
                *sum += u64::from(k);
            }
        }
    }
    // every bin is exercised
    assert!(per_bin.iter().all(|&k| k > 100), "{per_bin:?}");
}

#[test]
fn approach_bins_are_read_only_on_request() {
    let s = Scenario::default_scenario();
    let d = demand(&s);
    let program = SignalProgram::fixed_time(&s.signal, 30);
    let run = |sensors: Sensors| {
        let mut e = Engine::new(
            &s,
            Departures::Poisson(d.clone()),
            EngineConfig {
                seed: 1,
                sensors,
                ..EngineConfig::default()
            },
        );
        drive(&mut e, &program)
    };
    let without = run(Sensors::default());
    let with = run(Sensors {
        approach: true,
        ..Sensors::default()
    });
    let mut moving = 0u64;
    for (a, b) in without.iter().zip(&with) {
        for (x, y) in a.iter().zip(b) {
            assert_eq!(x.approach_moving, [0; APPROACH_BINS]);
            assert_eq!(x.halting, y.halting, "the same simulation either way");
            // moving and halting vehicles make up the lane's vehicles
            let m: u32 = y.approach_moving.iter().sum();
            assert_eq!(m + y.halting, y.vehicles);
            moving += u64::from(m);
        }
    }
    assert!(moving > 1000, "{moving}");
}
