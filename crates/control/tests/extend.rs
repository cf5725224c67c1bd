//! The extend task over the native engine: greens stay within their phase's [min, max], the
//! phases keep their order, holding and ending do what they say, and the task run by a rule
//! gives exactly the day the decision loop gives with the same rule as a controller.

use greentime_control::extend_mdp::{EXTEND_SENSORS, ExtendMdp, extend_observation_dim};
use greentime_control::{Controller, Decision, run_day};
use greentime_engine::{Departures, Engine, EngineConfig};
use greentime_scenario::{Counts, DaySpec, Demand, Scenario};
use greentime_simulator::{Sensors, SimError};

const HORIZON_S: u32 = 9 * 3600;

fn setup() -> (Scenario, Demand) {
    let s = Scenario::default_scenario();
    let p = Counts::default_counts(&s)
        .profile(DaySpec::AverageWeekday, || 0)
        .unwrap();
    (s.clone(), Demand::new(&s, &p, 1.15).unwrap())
}

fn engine(s: &Scenario, d: &Demand, seed: u64) -> Engine {
    Engine::new(
        s,
        Departures::Poisson(d.clone()),
        EngineConfig {
            seed,
            sensors: EXTEND_SENSORS,
            ..EngineConfig::default()
        },
    )
}

fn mdp(s: &Scenario, d: &Demand, interval_s: u32) -> ExtendMdp<Engine> {
    let (s2, d2) = (s.clone(), d.clone());
    let factory =
        Box::new(move |seed: u64| -> Result<Engine, SimError> { Ok(engine(&s2, &d2, seed)) });
    ExtendMdp::new(
        factory,
        &s.signal,
        s.controlled_lanes.len(),
        HORIZON_S,
        interval_s,
    )
}

/// Runs an episode with `policy(observation) -> action`; returns the day and the rewards' sum.
fn episode(
    m: &mut ExtendMdp<Engine>,
    seed: u64,
    mut policy: impl FnMut(&[f32]) -> f64,
) -> (greentime_control::DayRun, f64, f64) {
    let mut obs = m.reset(seed).unwrap();
    let (mut reward, mut dt) = (0.0, 0.0);
    loop {
        assert_eq!(obs.len(), m.obs_dim());
        let st = m.step(policy(&obs)).unwrap();
        reward += st.reward;
        dt += st.dt;
        obs = st.obs;
        if let Some(run) = st.episode {
            assert!(st.truncated);
            return (run, reward, dt);
        }
    }
}

/// The rule "hold until `green_s` into the green", as a controller.
struct HoldUntil(u32);

impl Controller for HoldUntil {
    fn name(&self) -> String {
        "hold-until".into()
    }
    fn green_s(&mut self, d: &Decision<'_>) -> f64 {
        f64::from(d.phase_plan().min_green_s)
    }
    fn extend(&mut self, d: &Decision<'_>) -> bool {
        d.green_elapsed_s < self.0
    }
    fn sensors(&self) -> Sensors {
        EXTEND_SENSORS
    }
}

#[test]
fn greens_stay_in_bounds_and_in_order() {
    let (s, d) = setup();
    let mut m = mdp(&s, &d, 1);
    let lanes = s.controlled_lanes.len();
    assert_eq!(
        m.obs_dim(),
        extend_observation_dim(lanes, s.signal.phases.len())
    );
    // a pseudo-random policy: holds and ends at every sort of moment
    let mut x = 12345u64;
    let (run, _, dt) = episode(&mut m, 3, |_| {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        if (x >> 33).is_multiple_of(3) {
            -1.0
        } else {
            1.0
        }
    });
    assert!(run.greens.len() > 300, "{} greens", run.greens.len());
    let phases = s.signal.phases.len();
    let mut lengths = std::collections::HashSet::new();
    for (k, g) in run.greens.iter().enumerate() {
        let p = &s.signal.phases[g.phase];
        assert_eq!(
            g.phase,
            (run.greens[0].phase + k) % phases,
            "phase order at green {k}"
        );
        assert!(
            (p.min_green_s..=p.max_green_s).contains(&g.green_s),
            "green {k}: {} s outside [{}, {}]",
            g.green_s,
            p.min_green_s,
            p.max_green_s
        );
        lengths.insert(g.green_s);
    }
    assert!(lengths.len() > 10, "greens of too few lengths: {lengths:?}");
    // every second after the first decision is in some step
    let first = f64::from(s.signal.phases[0].min_green_s);
    assert_eq!(dt, f64::from(HORIZON_S) - first);
}

#[test]
fn always_hold_runs_maximum_greens_and_never_minimum_ones() {
    let (s, d) = setup();
    let mut m = mdp(&s, &d, 1);
    let (held, _, _) = episode(&mut m, 1, |_| 1.0);
    let (ended, _, _) = episode(&mut m, 1, |_| -1.0);
    let last = |r: &greentime_control::DayRun| r.greens.len() - 1; // the horizon may cut the last
    for g in &held.greens[..last(&held)] {
        assert_eq!(g.green_s, s.signal.phases[g.phase].max_green_s);
    }
    for g in &ended.greens[..last(&ended)] {
        assert_eq!(g.green_s, s.signal.phases[g.phase].min_green_s);
    }
}

#[test]
fn the_task_and_the_decision_loop_agree() {
    let (s, d) = setup();
    for interval_s in [1, 4] {
        let mut m = mdp(&s, &d, interval_s);
        let hold_until = 30;
        // the observation's last value is the seconds into the green
        let (run, reward, _) = episode(&mut m, 2, |obs| {
            if (obs[obs.len() - 1] as u32) < hold_until {
                1.0
            } else {
                -1.0
            }
        });
        let mut controller = HoldUntil(hold_until);
        let day = run_day(
            &mut engine(&s, &d, 2),
            &s.signal,
            &mut controller,
            HORIZON_S,
        )
        .unwrap();
        if interval_s == 1 {
            assert_eq!(run.greens, day.greens);
            assert_eq!(run.metrics.delay_s_per_veh, day.metrics.delay_s_per_veh);
            assert_eq!(run.metrics.co2_g_per_veh, day.metrics.co2_g_per_veh);
        } else {
            // holding 4 s at a time from the 15-s minimum decides at 15, 19, 23, 27 and 31 s:
            // the 30-s rule's greens last 31 s
            let min_s = s.signal.phases[0].min_green_s;
            assert_eq!(min_s, 15);
            assert!(
                run.greens[..run.greens.len() - 1]
                    .iter()
                    .all(|g| g.green_s == 31)
            );
            assert!(
                day.greens[..day.greens.len() - 1]
                    .iter()
                    .all(|g| g.green_s == 30)
            );
        }
        // the rewards are minus the network's halting vehicle-seconds per lane, over every
        // second but the first green's minimum
        let halting_veh_s = run.metrics.delay_s_per_veh * run.metrics.throughput_veh;
        let rewarded = -reward * s.controlled_lanes.len() as f64;
        assert!(
            rewarded <= halting_veh_s + 1e-6 && rewarded > 0.99 * halting_veh_s,
            "rewards {rewarded} vs halting {halting_veh_s} veh·s"
        );
    }
}
