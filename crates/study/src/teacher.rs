//! Teachers for behaviour cloning: a classical controller's hold-or-end decisions on the days
//! it runs, recorded as (extend observation, action) pairs for [`greentime_rl::Ppo::imitate`].

use anyhow::Result;
use greentime_control::extend_mdp::ExtendFeatures;
use greentime_control::{Controller, Decision, GapActuated, run_day};
use greentime_rl::ImitationConfig;
use greentime_simulator::Sensors;
use serde::{Deserialize, Serialize};

use crate::run::Inputs;

/// The teacher's days are seeded from here on, apart from the evaluation seeds (0, 1, ...).
pub const TEACHER_SEED_BASE: u64 = 1_000_000;

/// A warm start: gap-actuation's decisions cloned before PPO (`--imitate gap-actuated`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Imitation {
    /// The teacher's max gap, s.
    pub max_gap_s: f64,
    /// Days the teacher runs (each a seed from [`TEACHER_SEED_BASE`]).
    pub days: u32,
    /// Passes over the recorded decisions.
    pub epochs: usize,
}

impl Imitation {
    /// The fit's settings.
    pub fn config(&self) -> ImitationConfig {
        ImitationConfig {
            epochs: self.epochs,
            ..ImitationConfig::default()
        }
    }
}

/// Records a controller's extend decisions as +1 (hold) / −1 (end).
struct Recorder<C: Controller> {
    teacher: C,
    features: ExtendFeatures,
    obs: Vec<f32>,
    actions: Vec<f32>,
}

impl<C: Controller> Controller for Recorder<C> {
    fn name(&self) -> String {
        self.teacher.name()
    }
    fn green_s(&mut self, d: &Decision<'_>) -> f64 {
        self.teacher.green_s(d)
    }
    fn extend(&mut self, d: &Decision<'_>) -> bool {
        let hold = self.teacher.extend(d);
        self.obs.extend(self.features.observe(d));
        self.actions.push(if hold { 1.0 } else { -1.0 });
        hold
    }
    fn sensors(&self) -> Sensors {
        Sensors::ALL
    }
}

/// The teacher's decisions over its days on `inputs`: observations of `features` (row-major)
/// and actions.
pub fn teacher_decisions(
    inputs: &Inputs,
    imitation: &Imitation,
    features: ExtendFeatures,
) -> Result<(Vec<f32>, Vec<f32>)> {
    let mut rec = Recorder {
        features,
        teacher: GapActuated {
            max_gap_s: imitation.max_gap_s,
        },
        obs: Vec::new(),
        actions: Vec::new(),
    };
    for day in 0..u64::from(imitation.days.max(1)) {
        let mut engine = inputs.engine(TEACHER_SEED_BASE + day, Sensors::ALL)?;
        run_day(
            &mut engine,
            &inputs.scenario.signal,
            &mut rec,
            inputs.horizon_s,
        )?;
    }
    if rec.actions.is_empty() {
        anyhow::bail!(
            "the teacher made no hold-or-end decision in {} day(s) of {} s: nothing to imitate",
            imitation.days,
            inputs.horizon_s
        );
    }
    Ok((rec.obs, rec.actions))
}
