//! A trained policy as a signal controller: deterministic (mean) actions.

use greentime_control::mdp::{action_to_green, observation};
use greentime_control::{Controller, Decision};
use greentime_rl::Policy;
use greentime_simulator::Sensors;

/// Picks each green with a trained PPO policy's mean action.
pub struct PolicyController {
    /// The trained policy (its observation normalisation included).
    pub policy: Policy,
    /// The controller's name in tables and provenance.
    pub name: String,
}

impl Controller for PolicyController {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn green_s(&mut self, decision: &Decision<'_>) -> f64 {
        let obs = observation(decision);
        match self.policy.act_deterministic(&obs) {
            Ok(a) if a[0].is_finite() => action_to_green(f64::from(a[0]), decision.phase_plan()),
            // a loaded policy (finite weights, layout checked) cannot fail or return NaN on a
            // well-sized observation; if it does, the loop rejects the NaN with a clear error
            // rather than `action_to_green` taking it for the middle green
            _ => f64::NAN,
        }
    }

    /// The observation holds each lane's waiting time.
    fn sensors(&self) -> Sensors {
        Sensors {
            waiting: true,
            ..Sensors::default()
        }
    }
}
