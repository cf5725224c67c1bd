//! The environment over the native engine: observation layout, truncation at the horizon,
//! a fresh simulation per reset, and consistency with the controllers' decision loop.

use greentime_control::mdp::{RewardConfig, RewardForm, RewardPreset, SignalEnv, action_to_green};
use greentime_control::{FixedTime, run_day};
use greentime_engine::{Departures, Engine, EngineConfig};
use greentime_scenario::{Counts, DaySpec, Demand, Scenario};
use greentime_simulator::SimError;

const HORIZON_S: u32 = 3 * 3600;

fn setup() -> (Scenario, Demand) {
    let s = Scenario::default_scenario();
    let c = Counts::default_counts(&s);
    let p = c.profile(DaySpec::AverageWeekday, || 0).unwrap();
    let d = Demand::new(&s, &p, 1.0).unwrap();
    (s, d)
}

fn env(form: RewardForm) -> (SignalEnv<Engine>, Scenario, Demand) {
    let (s, d) = setup();
    let (s2, d2) = (s.clone(), d.clone());
    let factory = Box::new(move |seed: u64| -> Result<Engine, SimError> {
        Ok(Engine::new(
            &s2,
            Departures::Poisson(d2.clone()),
            EngineConfig {
                seed,
                ..EngineConfig::default()
            },
        ))
    });
    let e = SignalEnv::new(
        factory,
        &s.signal,
        s.controlled_lanes.len(),
        HORIZON_S,
        RewardConfig::preset(RewardPreset::Full, form),
    );
    (e, s, d)
}

#[test]
fn an_episode_runs_to_the_horizon_and_matches_the_controller_loop() {
    let (mut env, s, d) = env(RewardForm::Study);
    assert_eq!(env.obs_dim(), 2 * 12 + 4 + 1);
    let obs = env.reset(5).unwrap();
    assert_eq!(obs.len(), env.obs_dim());
    assert_eq!(&obs[24..28], &[1.0, 0.0, 0.0, 0.0], "phase 0 first");
    // action 0 → 37.5 s → rounded 38 s, every green
    let action = 2.0 * (30.0 - 15.0) / 45.0 - 1.0; // a 30-s green
    assert!((action_to_green(action, &s.signal.phases[0]) - 30.0).abs() < 1e-9);
    let mut steps = 0;
    let mut rewards = Vec::new();
    let last = loop {
        let st = env.step(action).unwrap();
        steps += 1;
        rewards.push(st.reward);
        assert_eq!(st.green_s, 30);
        assert!(st.reward.is_finite() && st.reward.abs() <= 100.0);
        if st.truncated {
            break st.episode;
        }
        assert_eq!(st.obs.len(), 29);
    };
    assert_eq!(steps, (HORIZON_S as f64 / 132.0 * 4.0).ceil() as usize);
    let run = last.expect("the last step carries the day's metrics");
    // the same day through the controller loop gives the same metrics
    let mut engine = Engine::new(
        &s,
        Departures::Poisson(d),
        EngineConfig {
            seed: 5,
            ..EngineConfig::default()
        },
    );
    let fixed = run_day(
        &mut engine,
        &s.signal,
        &mut FixedTime { green_s: 30.0 },
        HORIZON_S,
    )
    .unwrap();
    assert_eq!(run.metrics.delay_s_per_veh, fixed.metrics.delay_s_per_veh);
    assert_eq!(run.metrics.throughput_veh, fixed.metrics.throughput_veh);
    // stepping after the episode ended needs a reset
    assert!(env.step(0.0).is_err());
    // a new seed gives a new simulation
    let o5 = env.reset(5).unwrap();
    let mut again = vec![];
    for _ in 0..40 {
        again.push(env.step(action).unwrap().reward);
    }
    assert_eq!(&rewards[..40], &again[..], "same seed, same episode");
    env.reset(6).unwrap();
    let other: Vec<f64> = (0..40).map(|_| env.step(action).unwrap().reward).collect();
    assert_ne!(again, other);
    assert_eq!(o5, obs);
}

#[test]
fn per_second_form_discounts_by_duration() {
    let (mut env, _, _) = env(RewardForm::PerSecond);
    env.reset(1).unwrap();
    let st = env.step(-1.0).unwrap(); // 15 s green + 3 s yellow
    assert_eq!(st.dt, 18.0);
    let st = env.step(1.0).unwrap(); // 60 s + 3 s
    assert_eq!(st.dt, 63.0);
}
