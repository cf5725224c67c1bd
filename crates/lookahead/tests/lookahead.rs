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
        terminal_s: 0.0,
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
            terminal_s: 0.0,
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

/// Asks two second-by-second lookaheads, without and with a terminal price, for both options'
/// costs at every decision, and follows the first one's choice.
struct TerminalProbe {
    plain: ExtendLookahead,
    priced: ExtendLookahead,
    /// (plain end, plain hold, priced end, priced hold) per decision.
    costs: Vec<[f64; 4]>,
}

impl Controller for TerminalProbe {
    fn name(&self) -> String {
        "probe".into()
    }
    fn green_s(&mut self, d: &greentime_control::Decision<'_>) -> f64 {
        self.priced.green_s(d);
        self.plain.green_s(d)
    }
    fn extend(&mut self, d: &greentime_control::Decision<'_>) -> bool {
        let (e0, h0) = self.plain.option_costs(d).unwrap();
        let (e1, h1) = self.priced.option_costs(d).unwrap();
        self.costs.push([e0, h0, e1, h1]);
        let hold = h0 < e0;
        self.plain.follow(hold).unwrap();
        self.priced.follow(hold).unwrap();
        hold
    }
}

#[test]
fn a_terminal_price_adds_its_seconds_for_each_vehicle_halting_at_the_window_end() {
    const RUN_S: u32 = 600;
    const PRICE_S: f64 = 25.0;
    let s = Scenario::default_scenario();
    let d = peak(&s);
    let base: BaseFactory = Arc::new(|| Box::new(GapActuated { max_gap_s: 2.0 }));
    let la = |terminal_s| {
        let config = LookaheadConfig {
            arrivals: Arrivals::Clairvoyant,
            horizon_s: Some(90),
            coarse_step_s: 5,
            terminal_s,
        };
        ExtendLookahead::new(engine(&s, &d, 3), &s.signal, RUN_S, base.clone(), config).unwrap()
    };
    let mut probe = TerminalProbe {
        plain: la(0.0),
        priced: la(PRICE_S),
        costs: Vec::new(),
    };
    let mut day = DecisionLoop::new(engine(&s, &d, 3), &s.signal, RUN_S);
    day.join_program().unwrap();
    while !day.done() {
        let g = probe.green_s(&day.decision());
        day.run_green_with(g, "test", |d| probe.extend(d)).unwrap();
    }
    assert!(probe.costs.len() > 50, "{} decisions", probe.costs.len());
    let mut priced_queues = 0;
    for [e0, h0, e1, h1] in &probe.costs {
        for (plain, priced) in [(e0, e1), (h0, h1)] {
            // the same window's halting, plus the price of a whole number of halting vehicles
            let vehicles = (priced - plain) / PRICE_S;
            assert!(vehicles > -1e-9, "{plain} {priced}");
            assert!(
                (vehicles - vehicles.round()).abs() < 1e-6,
                "{plain} {priced}"
            );
            if vehicles.round() > 0.0 {
                priced_queues += 1;
            }
        }
    }
    // at the morning peak ×1.15 queues are left at most windows' ends
    assert!(priced_queues > probe.costs.len(), "{priced_queues}");
}
