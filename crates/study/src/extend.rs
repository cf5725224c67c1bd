//! The extend task (`--action extend`) as a PPO environment on the native engine, and a trained
//! extend policy as a signal controller.

use greentime_control::extend_mdp::{EXTEND_SENSORS, ExtendMdp, extend_observation};
use greentime_control::{Controller, Decision};
use greentime_engine::Engine;
use greentime_rl::{Env, EpisodeInfo, Policy, Transition};
use greentime_simulator::{Sensors, SimError};

use crate::run::Inputs;

/// The extend task as an [`Env`]: a new simulation seed per episode, truncation at the horizon.
pub struct ExtendEnv {
    inner: ExtendMdp<Engine>,
    episode_return: f64,
    length: usize,
}

impl ExtendEnv {
    /// The task on `inputs`' scenario and demand, deciding every `decision_interval_s` seconds.
    pub fn new(inputs: &Inputs, decision_interval_s: u32) -> ExtendEnv {
        let factory_inputs = inputs.clone();
        let factory = Box::new(move |seed: u64| -> Result<Engine, SimError> {
            factory_inputs
                .engine(seed, EXTEND_SENSORS)
                .map_err(|e| SimError::Invalid(format!("{e:#}")))
        });
        let s = &inputs.scenario;
        ExtendEnv {
            inner: ExtendMdp::new(
                factory,
                &s.signal,
                s.controlled_lanes.len(),
                inputs.horizon_s,
                decision_interval_s,
            ),
            episode_return: 0.0,
            length: 0,
        }
    }
}

impl Env for ExtendEnv {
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
            extra: vec![
                ("delay_s_per_veh".into(), run.metrics.delay_s_per_veh),
                ("queue_veh".into(), run.metrics.queue_veh),
                ("throughput_veh".into(), run.metrics.throughput_veh),
                ("mean_green_s".into(), run.metrics.mean_green_s),
            ],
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

/// A trained extend policy as a controller: each green runs its minimum, then is held while the
/// policy's mean action is positive.
pub struct ExtendPolicyController {
    /// The policy.
    pub policy: Policy,
    /// The name in tables.
    pub name: String,
    /// Seconds between decisions (the policy's decision interval).
    pub decision_interval_s: u32,
}

impl Controller for ExtendPolicyController {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn green_s(&mut self, decision: &Decision<'_>) -> f64 {
        f64::from(decision.phase_plan().min_green_s)
    }

    fn extend(&mut self, now: &Decision<'_>) -> bool {
        let into = now.green_elapsed_s - now.phase_plan().min_green_s;
        if !into.is_multiple_of(self.decision_interval_s.max(1)) {
            // inside an interval the policy chose to hold
            return true;
        }
        let obs = extend_observation(now);
        // a loaded policy (finite weights, layout checked) cannot fail on a well-sized
        // observation; if it did, ending the green is the safe answer
        self.policy
            .act_deterministic(&obs)
            .is_ok_and(|a| a[0] > 0.0)
    }

    fn sensors(&self) -> Sensors {
        EXTEND_SENSORS
    }
}
