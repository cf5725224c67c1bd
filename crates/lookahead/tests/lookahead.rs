//! The lookahead on the native engine: with clairvoyant futures and a window that reaches the
//! run's end it is never worse than its base controller (each decision keeps the base's own
//! choice among the candidates), and at a peak it is much better; the sampled variant decides
//! within the phase bounds and beats fixed-time.

use std::sync::Arc;

use greentime_control::{Controller, DecisionLoop, FixedTime, GapActuated};
use greentime_engine::{Departures, Engine, EngineConfig};
use greentime_lookahead::{Arrivals, BaseFactory, ExtendLookahead, Lookahead, LookaheadConfig};
use greentime_scenario::{Counts, DaySpec, Demand, DemandInterval, Scenario};
use greentime_simulator::Sensors;

const END_S: u32 = 1800;

/// The average weekday's 08:00 rates × 1.15, held for the whole run.
fn peak(s: &Scenario) -> Demand {
    let profile = Counts::default_counts(s)
        .profile(DaySpec::AverageWeekday, || 0)
        .unwrap();
    let mut d = Demand::new(s, &profile, 1.15).unwrap();
    let at_8 = d
        .intervals
        .iter()
        .find(|iv| iv.start_s <= 8 * 3600 && 8 * 3600 < iv.end_s)
        .unwrap()
        .clone();
    d.intervals = vec![DemandInterval {
        start_s: 0,
        end_s: END_S,
        ..at_8
    }];
    d
}

fn engine(s: &Scenario, d: &Demand, seed: u64) -> Engine {
    Engine::new(
        s,
        Departures::Poisson(d.clone()),
        EngineConfig {
            seed,
            sensors: Sensors::ALL,
            ..EngineConfig::default()
        },
    )
}

/// Runs `controller` for the whole run; returns the network's halting vehicle-seconds and the
/// greens run.
fn run(s: &Scenario, sim: Engine, controller: &mut dyn Controller) -> (f64, Vec<u32>) {
    let mut day = DecisionLoop::new(sim, &s.signal, END_S);
    day.join_program().unwrap();
    let (mut halting, mut greens) = (0.0, Vec::new());
    while !day.done() {
        let g = controller.green_s(&day.decision());
        let iv = day
            .run_green_with(g, "test", |d| controller.extend(d))
            .unwrap();
        halting += iv.network_halting_veh_s;
        greens.push(iv.green_s);
    }
    (halting, greens)
}

fn lookahead(
    s: &Scenario,
    d: &Demand,
    seed: u64,
    base: BaseFactory,
    arrivals: Arrivals,
) -> Lookahead {
    let config = LookaheadConfig {
        arrivals,
        // to the run's end: the rollouts then see every consequence of a green
        horizon_s: Some(END_S),
        coarse_step_s: 5,
    };
    Lookahead::new(engine(s, d, seed), &s.signal, END_S, base, config).unwrap()
}

#[test]
fn clairvoyant_is_never_worse_than_its_base() {
    let s = Scenario::default_scenario();
    let d = peak(&s);
    let bases: [(&str, BaseFactory); 2] = [
        (
            "fixed 30 s",
            Arc::new(|| Box::new(FixedTime { green_s: 30.0 })),
        ),
        (
            "gap-actuated",
            Arc::new(|| Box::new(GapActuated::default())),
        ),
    ];
    for (name, base) in bases {
        for seed in [0, 1] {
            let (base_halting, _) = run(&s, engine(&s, &d, seed), &mut *base());
            let mut la = lookahead(&s, &d, seed, base.clone(), Arrivals::Clairvoyant);
            let (la_halting, greens) = run(&s, engine(&s, &d, seed), &mut la);
            let stats = la.stats();
            assert!(la.error().is_none(), "{:?}", la.error());
            assert_eq!(stats.out_of_step, 0);
            assert_eq!(stats.decisions as usize, greens.len());
            eprintln!(
                "{name}, seed {seed}: base {base_halting} veh·s, clairvoyant {la_halting} veh·s ({} rollouts)",
                stats.rollouts
            );
            assert!(
                la_halting <= base_halting,
                "{name}, seed {seed}: lookahead {la_halting} > base {base_halting}"
            );
            // at a peak there is something to gain over either base: much over fixed-time,
            // a little over gap-actuation (a few per cent: docs/lookahead.md)
            let margin = if name == "gap-actuated" { 0.99 } else { 0.9 };
            assert!(
                la_halting < margin * base_halting,
                "{name}, seed {seed}: lookahead {la_halting} vs base {base_halting}"
            );
        }
    }
}

#[test]
fn sampled_decides_within_bounds_and_beats_fixed_time() {
    let s = Scenario::default_scenario();
    let d = peak(&s);
    let base: BaseFactory = Arc::new(|| Box::new(GapActuated::default()));
    let (fixed, _) = run(&s, engine(&s, &d, 2), &mut FixedTime { green_s: 30.0 });
    let arrivals = Arrivals::Sampled {
        futures: 3,
        seed: 7,
    };
    let mut la = lookahead(&s, &d, 2, base, arrivals);
    let (sampled, greens) = run(&s, engine(&s, &d, 2), &mut la);
    assert_eq!(la.name(), "lookahead-sampled");
    let (lo, hi) = s.signal.green_bounds_s();
    assert!(greens.iter().all(|&g| (lo..=hi).contains(&g)), "{greens:?}");
    // the decisions are the shadow's own: it stayed in step with the run
    assert_eq!(la.stats().out_of_step, 0);
    assert!(sampled < fixed, "sampled {sampled} vs fixed {fixed}");
    eprintln!("sampled {sampled} veh·s, fixed {fixed} veh·s, greens {greens:?}");
}

#[test]
fn second_by_second_clairvoyant_is_never_worse_than_its_base() {
    let s = Scenario::default_scenario();
    let d = peak(&s);
    let base: BaseFactory = Arc::new(|| Box::new(GapActuated { max_gap_s: 2.0 }));
    for seed in [0, 1] {
        let (base_halting, _) = run(&s, engine(&s, &d, seed), &mut *base());
        let config = LookaheadConfig {
            arrivals: Arrivals::Clairvoyant,
            horizon_s: Some(END_S),
            coarse_step_s: 5,
        };
        let mut la =
            ExtendLookahead::new(engine(&s, &d, seed), &s.signal, END_S, base.clone(), config)
                .unwrap();
        let (la_halting, greens) = run(&s, engine(&s, &d, seed), &mut la);
        assert!(la.error().is_none(), "{:?}", la.error());
        assert_eq!(la.stats().out_of_step, 0);
        assert!(
            la.stats().decisions > greens.len() as u64,
            "a decision per second"
        );
        eprintln!("seed {seed}: gap-actuated {base_halting}, second by second {la_halting}");
        assert!(
            la_halting <= base_halting,
            "seed {seed}: {la_halting} > base {base_halting}"
        );
        assert!(la_halting < 0.99 * base_halting);
    }
}
