//! The classical baselines on both backends, with real SUMO: with dawdling and speed spread off
//! (so that both simulators compute the same trajectories) the upstream detectors and the
//! outgoing-lane counts read the same on both, and so every baseline takes the same decisions;
//! and the saturation flows Webster uses agree between the engine and SUMO.

use greentime_control::{Controller, DecisionLoop, GapActuated, MaxPressure, Webster};
use greentime_engine::{Departures, Engine, EngineConfig};
use greentime_scenario::{Counts, DaySpec, Demand, Scenario, VehicleType};
use greentime_simulator::Simulator;
use greentime_study::saturation::{SaturationSetup, measure};
use greentime_sumo::{SumoOptions, SumoSim, find_sumo};

const HORIZON_S: u32 = 3600;

fn deterministic() -> VehicleType {
    VehicleType {
        sigma: 0.0,
        speed_dev: 0.0,
        ..VehicleType::default()
    }
}

/// The morning peak (06:00-07:00 of the average weekday), ×1.5 so that greens get extended.
fn peak(s: &Scenario) -> Demand {
    let mut p = Counts::default_counts(s)
        .profile(DaySpec::AverageWeekday, || 0)
        .unwrap();
    p.intervals.retain(|iv| iv.start_s >= 6 * 3600);
    for iv in &mut p.intervals {
        iv.start_s -= 6 * 3600;
        iv.end_s -= 6 * 3600;
    }
    Demand::new(s, &p, 1.5).unwrap()
}

/// What a controller did and saw: its greens, and at every question the detectors' seconds
/// since detection and the outgoing lanes' vehicles.
type Trace = (Vec<u32>, Vec<Vec<f64>>, Vec<Vec<u32>>);

/// Runs `controller` and records what it saw each time the loop asked it to extend.
fn trace(sim: &mut dyn Simulator, s: &Scenario, controller: &mut dyn Controller) -> Trace {
    let mut day = DecisionLoop::new(sim, &s.signal, HORIZON_S);
    let (mut since, mut down) = (Vec::new(), Vec::new());
    let mut greens = Vec::new();
    while !day.done() {
        let g = controller.green_s(&day.decision());
        let iv = day
            .run_green_with(g, "test", |d| {
                since.push(d.readings.iter().map(|r| r.since_detection_s).collect());
                down.push(d.downstream.iter().map(|r| r.vehicles).collect());
                controller.extend(d)
            })
            .unwrap();
        greens.push(iv.green_s);
    }
    day.finish().unwrap();
    (greens, since, down)
}

fn both(s: &Scenario, make: impl Fn() -> Box<dyn Controller>) -> [Trace; 2] {
    let demand = peak(s);
    let seed = 3;
    let mut engine = Engine::new(
        s,
        Departures::Poisson(demand.clone()),
        EngineConfig {
            vtype: deterministic(),
            seed,
            ..EngineConfig::default()
        },
    );
    let native = trace(&mut engine, s, make().as_mut());
    let opts = SumoOptions {
        seed,
        horizon_s: HORIZON_S,
        vtype: deterministic(),
        sensors: greentime_simulator::Sensors::ALL,
        ..SumoOptions::default()
    };
    let mut sumo =
        SumoSim::launch(s, &demand, &opts).unwrap_or_else(|e| panic!("this test needs SUMO: {e}"));
    let on_sumo = trace(&mut sumo, s, make().as_mut());
    [native, on_sumo]
}

#[test]
fn gap_actuated_decides_the_same_on_both_backends() {
    let s = Scenario::default_scenario();
    let [native, sumo] = both(&s, || Box::new(GapActuated::default()));
    assert_eq!(native.0, sumo.0, "green sequence");
    let extended = native
        .0
        .iter()
        .filter(|&&g| g > s.signal.phases[0].min_green_s)
        .count();
    assert!(extended > 10, "only {extended} greens were extended");
    assert!(native.0.iter().all(|&g| (15..=60).contains(&g)));
    // the detector readings the controller saw, second by second
    assert_eq!(native.1.len(), sumo.1.len());
    let mut worst: f64 = 0.0;
    for (a, b) in native.1.iter().zip(&sumo.1) {
        for (x, y) in a.iter().zip(b) {
            worst = worst.max((x - y).abs());
        }
    }
    assert!(
        worst < 1e-6,
        "since-detection readings differ by up to {worst} s"
    );
}

#[test]
fn max_pressure_and_webster_decide_the_same_on_both_backends() {
    let s = Scenario::default_scenario();
    let [native, sumo] = both(&s, || {
        Box::new(MaxPressure {
            threshold_veh: 40.0,
        })
    });
    assert_eq!(native.0, sumo.0, "max-pressure green sequence");
    let distinct: std::collections::BTreeSet<u32> = native.0.iter().copied().collect();
    assert!(
        distinct.len() > 5,
        "max-pressure greens hardly vary: {distinct:?}"
    );
    // the downstream counts at the end of every green
    assert_eq!(native.2, sumo.2);
    assert!(native.2.iter().flatten().any(|&v| v > 0));

    let counts = Counts::default_counts(&s);
    let profile = counts.profile(DaySpec::AverageWeekday, || 0).unwrap();
    let webster = Webster::design(&s, &profile, 1.0, &[1900.0; 12]);
    let [native, sumo] = both(&s, || Box::new(webster.clone()));
    assert_eq!(native.0, sumo.0, "webster green sequence");
}

#[test]
fn saturation_flows_agree_between_the_engine_and_sumo() {
    let s = Scenario::default_scenario();
    let setup = SaturationSetup {
        horizon_s: 3600,
        ..SaturationSetup::for_scenario(&s)
    };
    let demand = Demand::new(&s, &setup.profile(&s), 1.0).unwrap();
    let mut engine = Engine::new(
        &s,
        Departures::Poisson(demand.clone()),
        EngineConfig::default(),
    );
    let native = measure(&mut engine, &s, &setup).unwrap();
    let opts = SumoOptions {
        horizon_s: setup.horizon_s,
        ..SumoOptions::default()
    };
    find_sumo(None).unwrap_or_else(|e| panic!("this test needs SUMO: {e}"));
    // without the crossings the measurement refuses to run rather than read zeros
    let mut blind = SumoSim::launch(&s, &demand, &opts).unwrap();
    let e = measure(&mut blind, &s, &setup).unwrap_err();
    assert!(e.to_string().contains("stop lines"), "{e}");
    drop(blind);
    let opts = SumoOptions {
        sensors: greentime_study::saturation::SATURATION_SENSORS,
        ..opts
    };
    find_sumo(None).unwrap_or_else(|e| panic!("this test needs SUMO: {e}"));
    let mut sumo = SumoSim::launch(&s, &demand, &opts).unwrap();
    let on_sumo = measure(&mut sumo, &s, &setup).unwrap();
    for (a, b) in native.iter().zip(&on_sumo) {
        assert!(
            a.seconds > 500,
            "{}: only {} s saturated",
            a.lane,
            a.seconds
        );
        // a through lane discharges at 1800-2100 veh/h, a turn lane slower
        assert!(
            (1200.0..2200.0).contains(&a.veh_per_h),
            "{}: {}",
            a.lane,
            a.veh_per_h
        );
        let rel = (a.veh_per_h - b.veh_per_h).abs() / b.veh_per_h;
        assert!(
            rel < 0.03,
            "{}: native {:.0} vs sumo {:.0} veh/h",
            a.lane,
            a.veh_per_h,
            b.veh_per_h
        );
    }
    let through = native.iter().find(|r| r.lane == "W2C_1").unwrap();
    let right = native.iter().find(|r| r.lane == "W2C_0").unwrap();
    assert!(
        right.veh_per_h < 0.8 * through.veh_per_h,
        "right turns discharge slower"
    );
}
