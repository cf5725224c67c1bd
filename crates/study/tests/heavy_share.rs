//! The default scenario's optional heavy-vehicle share: the study's arrivals, each a truck with
//! the given probability, on both simulators; none by default.

use greentime_control::FixedTime;
use greentime_scenario::DaySpec;
use greentime_scenario::routes::depart::DepartLane;
use greentime_study::{Backend, Inputs, run_on};

fn inputs(share: f64) -> Inputs {
    Inputs {
        heavy_share: share,
        ..Inputs::default_for(DaySpec::AverageWeekday, 1.0, 7200)
    }
}

#[test]
fn a_share_of_the_study_arrivals_are_trucks() {
    assert!(
        inputs(0.0).realisation(3).unwrap().is_none(),
        "the study has none"
    );
    let real = inputs(0.15).realisation(3).unwrap().unwrap();
    let demand = inputs(0.0).demand(3).unwrap();
    let arrivals = greentime_scenario::ArrivalStream::new(demand.clone(), 3).collect(7200);
    // the same arrival times and lanes as the study's cars
    assert_eq!(real.departures.len(), arrivals.len());
    for (d, a) in real.departures.iter().zip(&arrivals) {
        assert_eq!(d.depart_step_s(), a.time_s);
        assert_eq!(d.lane, DepartLane::Index(demand.flows[a.flow].depart_lane));
    }
    let trucks = real
        .departures
        .iter()
        .filter(|d| real.types[d.vtype].vclass == "truck")
        .count();
    let n = real.departures.len() as f64;
    let expected = 0.15 * n;
    let sd = (n * 0.15 * 0.85).sqrt();
    assert!(
        (trucks as f64 - expected).abs() < 4.0 * sd,
        "{trucks} trucks of {n}"
    );
}

#[test]
fn trucks_run_on_both_simulators_and_raise_the_emissions() {
    let cars = run_on(
        Backend::Native,
        None,
        &inputs(0.0),
        &mut FixedTime { green_s: 30.0 },
        1,
    )
    .unwrap();
    let native = run_on(
        Backend::Native,
        None,
        &inputs(0.3),
        &mut FixedTime { green_s: 30.0 },
        1,
    )
    .unwrap();
    let sumo = run_on(
        Backend::Sumo,
        None,
        &inputs(0.3),
        &mut FixedTime { green_s: 30.0 },
        1,
    )
    .unwrap();
    assert_eq!(native.metrics.throughput_veh, sumo.metrics.throughput_veh);
    assert_eq!(native.metrics.throughput_veh, cars.metrics.throughput_veh);
    // a rigid truck burns about half as much again as the study's car
    assert!(
        native.metrics.co2_g_per_veh > 1.1 * cars.metrics.co2_g_per_veh,
        "{:?}",
        native.metrics
    );
    let rel = |a: f64, b: f64| (a / b - 1.0).abs();
    assert!(
        rel(native.metrics.co2_g_per_veh, sumo.metrics.co2_g_per_veh) < 0.03,
        "{:?} {:?}",
        native.metrics,
        sumo.metrics
    );
    assert!(
        rel(native.metrics.delay_s_per_veh, sumo.metrics.delay_s_per_veh) < 0.1,
        "{:?} {:?}",
        native.metrics,
        sumo.metrics
    );
}
