//! A trained policy as a signal controller: deterministic (mean) actions, in the action mode it
//! was trained for — a green's duration at its start (the study's task) or, in the extend task,
//! hold or end every few seconds after the minimum.

use greentime_control::extend_mdp::ExtendFeatures;
use greentime_control::mdp::{action_to_green, observation, observation_dim};
use greentime_control::{Controller, Decision};
use greentime_rl::Policy;
use greentime_scenario::Scenario;
use greentime_simulator::Sensors;
use serde::{Deserialize, Serialize};

/// What a policy's action decides.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ActionMode {
    /// The green's duration, once at its start (`--action duration`, the study's task).
    #[default]
    Duration,
    /// After the minimum green, every `decision_interval_s` seconds: hold or end the green
    /// (`--action extend`).
    Extend {
        /// Seconds between decisions.
        decision_interval_s: u32,
        /// What the observation holds (manifests from before record none: the detectors).
        #[serde(default, skip_serializing_if = "ExtendFeatures::is_default")]
        features: ExtendFeatures,
    },
}

impl ActionMode {
    /// The observation size of the mode on `scenario`.
    pub fn obs_dim(self, scenario: &Scenario) -> usize {
        let (lanes, phases) = (
            scenario.controlled_lanes.len(),
            scenario.signal.phases.len(),
        );
        match self {
            ActionMode::Duration => observation_dim(lanes, phases),
            ActionMode::Extend { features, .. } => features.dim(lanes, phases),
        }
    }

    /// The mode a policy's manifest metadata records (policies from before the extend task
    /// record none: duration).
    pub fn of_metadata(metadata: &serde_json::Value) -> anyhow::Result<ActionMode> {
        match metadata.get("action_mode") {
            None => Ok(ActionMode::Duration),
            Some(v) => serde_json::from_value(v.clone()).map_err(|e| {
                anyhow::anyhow!("the manifest's action_mode {v} is not an action mode: {e}")
            }),
        }
    }
}

/// Decides with a trained PPO policy's mean action.
#[derive(Clone)]
pub struct PolicyController {
    /// The trained policy (its observation normalisation included).
    pub policy: Policy,
    /// The controller's name in tables and provenance.
    pub name: String,
    /// What its action decides.
    pub action: ActionMode,
}

impl PolicyController {
    /// A policy of the study's task (green durations).
    pub fn duration(policy: Policy, name: &str) -> PolicyController {
        PolicyController {
            policy,
            name: name.into(),
            action: ActionMode::Duration,
        }
    }
}

impl Controller for PolicyController {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn green_s(&mut self, decision: &Decision<'_>) -> f64 {
        if let ActionMode::Extend { .. } = self.action {
            return f64::from(decision.phase_plan().min_green_s);
        }
        let obs = observation(decision);
        match self.policy.act_deterministic(&obs) {
            Ok(a) if a[0].is_finite() => action_to_green(f64::from(a[0]), decision.phase_plan()),
            // a loaded policy (finite weights, layout checked) cannot fail or return NaN on a
            // well-sized observation; if it does, the loop rejects the NaN with a clear error
            // rather than `action_to_green` taking it for the middle green
            _ => f64::NAN,
        }
    }

    fn extend(&mut self, now: &Decision<'_>) -> bool {
        let ActionMode::Extend {
            decision_interval_s,
            features,
        } = self.action
        else {
            return false;
        };
        let into = now.green_elapsed_s - now.phase_plan().min_green_s;
        if !into.is_multiple_of(decision_interval_s.max(1)) {
            // inside an interval the policy chose to hold
            return true;
        }
        // a loaded policy cannot fail on a well-sized observation; if it did, ending the
        // green is the safe answer
        self.policy
            .act_deterministic(&features.observe(now))
            .is_ok_and(|a| a[0] > 0.0)
    }

    /// The duration task observes each lane's waiting time; the extend task the counts and
    /// the detectors (and the approach bins with [`ExtendFeatures::Approach`]).
    fn sensors(&self) -> Sensors {
        match self.action {
            ActionMode::Duration => Sensors {
                waiting: true,
                ..Sensors::default()
            },
            ActionMode::Extend { features, .. } => features.sensors(),
        }
    }
}
