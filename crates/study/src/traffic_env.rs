//! A decision task as a PPO environment ([`greentime_rl::Env`]) on the native engine: the
//! study's green durations or the extend task, a new simulation seed per episode, the day drawn
//! per episode for a `weekdays` mix, truncation (not termination) at the horizon.

use greentime_control::extend_mdp::{ExtendFeatures, ExtendMdp};
use greentime_control::mdp::{ENV_SENSORS, RewardConfig, SignalEnv, SignalTask};
use greentime_engine::Engine;
use greentime_rl::{Env, EpisodeInfo, Transition};
use greentime_simulator::{Metric, SimError};

use crate::run::Inputs;

/// The metrics of each episode's day that go into its [`EpisodeInfo::extra`], as the trainer's
/// log and `train`'s progress show them.
pub const EPISODE_METRICS: [Metric; 4] = [
    Metric::DelaySPerVeh,
    Metric::QueueVeh,
    Metric::ThroughputVeh,
    Metric::MeanGreenS,
];

/// The environment PPO trains on: a task ([`SignalEnv`] by default) and its episode's tallies.
pub struct TrafficEnv<T: SignalTask = SignalEnv<Engine>> {
    inner: T,
    episode_return: f64,
    length: usize,
}

/// Builds the native engine of an episode with `sensors` (the inputs were checked before).
fn engine_factory(
    inputs: &Inputs,
    sensors: greentime_simulator::Sensors,
) -> greentime_control::mdp::SimFactory<Engine> {
    let inputs = inputs.clone();
    Box::new(move |seed: u64| -> Result<Engine, SimError> {
        inputs
            .engine(seed, sensors)
            .map_err(|e| SimError::Invalid(format!("{e:#}")))
    })
}

impl TrafficEnv<ExtendMdp<Engine>> {
    /// The extend task over `inputs`' scenario and demand, deciding every
    /// `decision_interval_s` seconds, observing `features`.
    pub fn extend(inputs: &Inputs, decision_interval_s: u32, features: ExtendFeatures) -> Self {
        let s = &inputs.scenario;
        TrafficEnv {
            inner: ExtendMdp::new(
                engine_factory(inputs, features.sensors()),
                &s.signal,
                s.controlled_lanes.len(),
                inputs.horizon_s,
                decision_interval_s,
            )
            .with_features(features),
            episode_return: 0.0,
            length: 0,
        }
    }
}

impl TrafficEnv {
    /// An environment over `inputs`' scenario and demand, rewarded by `reward`.
    pub fn new(inputs: &Inputs, reward: RewardConfig) -> TrafficEnv {
        let factory = engine_factory(inputs, ENV_SENSORS);
        let s = &inputs.scenario;
        TrafficEnv {
            inner: SignalEnv::new(
                factory,
                &s.signal,
                s.controlled_lanes.len(),
                inputs.horizon_s,
                reward,
            ),
            episode_return: 0.0,
            length: 0,
        }
    }
}

impl<T: SignalTask> Env for TrafficEnv<T> {
    fn obs_dim(&self) -> usize {
        self.inner.obs_dim()
    }

    fn reset(&mut self, seed: u64) -> Vec<f32> {
        self.episode_return = 0.0;
        self.length = 0;
        // the inputs were validated when the environment was built: the native engine cannot
        // fail on them
        self.inner
            .reset(seed)
            .expect("the native engine starts on validated inputs")
    }

    fn step(&mut self, action: f32) -> Transition {
        let st = self
            .inner
            .step(f64::from(action))
            .expect("the native engine steps without failing");
        self.episode_return += st.reward;
        self.length += 1;
        let info = st.episode.as_ref().map(|run| EpisodeInfo {
            episode_return: self.episode_return,
            length: self.length,
            extra: EPISODE_METRICS
                .iter()
                .map(|m| (m.name().to_string(), m.of(&run.metrics)))
                .collect(),
        });
        Transition {
            obs: st.obs,
            reward: st.reward as f32,
            terminated: false,
            truncated: st.truncated,
            dt: st.dt as f32,
            info,
        }
    }
}
