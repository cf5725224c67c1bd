//! Cost-sensitive DAgger: deterministic (the same settings give the same policy), the student's
//! iterations add labels to the teacher's, and the policy it returns acts like the one kept
//! after the last iteration.

use greentime_control::extend_mdp::ExtendFeatures;
use greentime_rl::{Ppo, PpoConfig};
use greentime_scenario::DaySpec;
use greentime_study::Inputs;
use greentime_study::dagger::{Dagger, distil};

#[test]
fn dagger_is_deterministic_and_aggregates_the_student_s_labels() {
    // 8 h from midnight: the morning traffic starts, so that holding has a price
    let inputs = Inputs::default_for(DaySpec::AverageWeekday, 1.0, 8 * 3600);
    let s = &inputs.scenario;
    let features = ExtendFeatures::Approach;
    let dim = features.dim(s.controlled_lanes.len(), s.signal.phases.len());
    let dagger = Dagger {
        iterations: 1,
        days: 1,
        futures: 2,
        window_s: 60,
        epochs: 2,
        ..Dagger::default()
    };
    let start = || {
        Ok(Ppo::new(
            PpoConfig {
                seed: 5,
                ..PpoConfig::default()
            },
            dim,
        )?)
    };
    let run = || {
        let mut kept = Vec::new();
        let (ppo, logs) = distil(&inputs, features, &dagger, &start, |_, ppo| {
            kept.push(ppo.policy()?);
            Ok(())
        })
        .unwrap();
        (ppo.policy().unwrap(), logs, kept)
    };
    let (a, logs_a, kept) = run();
    let (b, logs_b, _) = run();
    assert_eq!(logs_a.len(), 2);
    let fields = |l: &greentime_study::dagger::IterationLog| {
        (
            l.samples,
            l.hold_share,
            l.driver_delay_s_per_veh,
            l.mse.to_bits(),
        )
    };
    assert_eq!(
        logs_a.iter().map(fields).collect::<Vec<_>>(),
        logs_b.iter().map(fields).collect::<Vec<_>>()
    );
    assert!(logs_a[0].samples > 100, "{:?}", logs_a[0]);
    assert!(logs_a[1].samples > logs_a[0].samples, "{logs_a:?}");
    // some labels favour holding and some ending
    assert!(logs_a[0].hold_share > 0.05 && logs_a[0].hold_share < 0.95);
    let probe: Vec<f32> = (0..dim).map(|i| (i % 7) as f32).collect();
    let act = |p: &greentime_rl::Policy| p.act_deterministic(&probe).unwrap();
    assert_eq!(act(&a), act(&b));
    assert_eq!(act(&a), act(kept.last().unwrap()));
}
