//! A trained extend policy (`--action extend`) as a signal controller; its environment is
//! [`crate::traffic_env::TrafficEnv::extend`].

use greentime_control::extend_mdp::{EXTEND_SENSORS, extend_observation};
use greentime_control::{Controller, Decision};
use greentime_rl::Policy;
use greentime_simulator::Sensors;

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
