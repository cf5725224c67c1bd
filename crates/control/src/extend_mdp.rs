//! The extend task as an MDP over any [`Simulator`] (`--action extend`): each green runs its
//! minimum, then every `decision_interval_s` seconds the policy holds it or ends it, up to the
//! maximum; the phase order and the transitions are the plan's, untouched.
//!
//! Observation, from what field detectors give (the readings a gap-actuated controller uses
//! and more): per controlled lane the halting vehicles, the moving vehicles (those approaching
//! the stop line), and the seconds since its upstream detector last saw a vehicle (capped);
//! then over the served lanes their halting and moving vehicles and the shortest of their
//! detector gaps, over the other lanes their halting vehicles; the phase one-hot; the seconds
//! into the green; with [`ExtendFeatures::Approach`], then per controlled lane its moving
//! vehicles by distance to the stop line ([`LaneReading::approach_moving`]). Action: one value,
//! hold when positive. Reward: minus the network's halting
//! vehicle-seconds over the step (the delay metric's numerator), per controlled lane; the
//! discount is per second.

use greentime_simulator::{APPROACH_BINS, LaneReading, Sensors, SimError, Simulator};
use serde::{Deserialize, Serialize};

use crate::controllers::Decision;
use crate::decision_loop::{DecisionLoop, GreenRun};
use crate::mdp::{DecisionStep, SignalTask, SimFactory, start_episode};
use greentime_scenario::SignalPlan;

/// Detector gaps above this are reported as this, s (a lane with no traffic for a minute is
/// as empty as one without for an hour).
pub const GAP_CAP_S: f64 = 30.0;

/// The readings the extend task observes.
pub const EXTEND_SENSORS: Sensors = Sensors {
    waiting: false,
    counts: true,
    detectors: true,
    outgoing: false,
    approach: false,
};

/// What the extend task's observation holds beyond the detector readings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ExtendFeatures {
    /// The detector readings only (see the module's doc).
    #[default]
    Detectors,
    /// Those, then each lane's moving vehicles by distance to the stop line.
    Approach,
    /// Those, then the time of day (its sine and cosine over 24 h): what the demand's rates
    /// depend on.
    ApproachClock,
}

impl ExtendFeatures {
    /// Whether these are the default features (manifests record only the others).
    pub fn is_default(&self) -> bool {
        *self == ExtendFeatures::default()
    }

    /// The readings the observation needs.
    pub fn sensors(self) -> Sensors {
        match self {
            ExtendFeatures::Detectors => EXTEND_SENSORS,
            ExtendFeatures::Approach | ExtendFeatures::ApproachClock => Sensors {
                approach: true,
                ..EXTEND_SENSORS
            },
        }
    }

    /// Observation size for `lanes` controlled lanes and `phases` phases.
    pub fn dim(self, lanes: usize, phases: usize) -> usize {
        extend_observation_dim(lanes, phases)
            + match self {
                ExtendFeatures::Detectors => 0,
                ExtendFeatures::Approach => APPROACH_BINS * lanes,
                ExtendFeatures::ApproachClock => APPROACH_BINS * lanes + 2,
            }
    }

    /// The observation of a decision inside a green.
    pub fn observe(self, d: &Decision<'_>) -> Vec<f32> {
        let mut obs = extend_observation(d);
        if self != ExtendFeatures::Detectors {
            obs.extend(
                d.readings
                    .iter()
                    .flat_map(|r: &LaneReading| r.approach_moving.map(|k| k as f32)),
            );
        }
        if self == ExtendFeatures::ApproachClock {
            let angle = std::f64::consts::TAU * f64::from(d.time_s % DAY_S) / f64::from(DAY_S);
            obs.extend([angle.sin() as f32, angle.cos() as f32]);
        }
        obs
    }
}

/// Seconds in a day, the period of [`ExtendFeatures::ApproachClock`]'s clock.
const DAY_S: u32 = 86_400;

/// Observation size for `lanes` controlled lanes and `phases` phases (the detector features).
pub fn extend_observation_dim(lanes: usize, phases: usize) -> usize {
    3 * lanes + 4 + phases + 1
}

/// The observation of a decision inside a green, with the detector features (see the
/// module's doc).
pub fn extend_observation(d: &Decision<'_>) -> Vec<f32> {
    let lanes = d.readings.len();
    let gap = |s: f64| {
        if s.is_finite() {
            s.min(GAP_CAP_S)
        } else {
            GAP_CAP_S
        }
    };
    let mut obs = Vec::with_capacity(extend_observation_dim(lanes, d.plan.phases.len()));
    for r in d.readings {
        obs.push(r.halting as f32);
        obs.push(r.vehicles.saturating_sub(r.halting) as f32);
        obs.push(gap(r.since_detection_s) as f32);
    }
    let served = &d.phase_plan().served_lanes;
    let (mut halting, mut moving, mut shortest_gap) = (0u32, 0u32, GAP_CAP_S);
    for &l in served {
        let r = &d.readings[l];
        halting += r.halting;
        moving += r.vehicles.saturating_sub(r.halting);
        shortest_gap = shortest_gap.min(gap(r.since_detection_s));
    }
    let all_halting: u32 = d.readings.iter().map(|r| r.halting).sum();
    obs.extend([
        halting as f32,
        moving as f32,
        shortest_gap as f32,
        all_halting.saturating_sub(halting) as f32,
    ]);
    for p in 0..d.plan.phases.len() {
        obs.push(if p == d.phase { 1.0 } else { 0.0 });
    }
    obs.push(d.green_elapsed_s as f32);
    obs
}

/// The extend task.
pub struct ExtendMdp<S: Simulator> {
    factory: SimFactory<S>,
    plan: SignalPlan,
    horizon_s: u32,
    decision_interval_s: u32,
    lanes: usize,
    features: ExtendFeatures,
    day: Option<(DecisionLoop<S>, GreenRun)>,
}

impl<S: Simulator> ExtendMdp<S> {
    /// The task over simulators from `factory`, under `plan`, for `horizon_s`, deciding every
    /// `decision_interval_s` seconds (at least 1).
    pub fn new(
        factory: SimFactory<S>,
        plan: &SignalPlan,
        lanes: usize,
        horizon_s: u32,
        decision_interval_s: u32,
    ) -> Self {
        ExtendMdp {
            factory,
            plan: plan.clone(),
            horizon_s,
            decision_interval_s: decision_interval_s.max(1),
            lanes,
            features: ExtendFeatures::default(),
            day: None,
        }
    }

    /// The task observing `features`.
    pub fn with_features(mut self, features: ExtendFeatures) -> Self {
        self.features = features;
        self
    }

    /// Observation size.
    pub fn obs_dim(&self) -> usize {
        self.features.dim(self.lanes, self.plan.phases.len())
    }

    /// Starts a new episode on a fresh simulation with `seed`: runs to the first decision.
    pub fn reset(&mut self, seed: u64) -> Result<Vec<f32>, SimError> {
        let mut day = start_episode(
            &mut self.factory,
            seed,
            self.features.sensors(),
            "the extend task observes vehicle counts and detector gaps",
            &self.plan,
            self.horizon_s,
        )?;
        let (green, _) = next_decision(&mut day, None)?;
        let obs = self.features.observe(&day.decision_in(&green));
        self.day = Some((day, green));
        Ok(obs)
    }

    /// Holds the green (`action` > 0) for the decision interval, or ends it and runs to the
    /// next decision; the step's `green_s` is the green it ended (0 when it held).
    pub fn step(&mut self, action: f64) -> Result<DecisionStep, SimError> {
        let (mut day, mut green) = self
            .day
            .take()
            .ok_or_else(|| SimError::Invalid("step before reset".into()))?;
        let start_s = day.simulator().time_s();
        let mut halting = green.interval().network_halting_veh_s;
        let hold = action > 0.0;
        if hold {
            for _ in 0..self.decision_interval_s {
                if !day.may_extend(&green) {
                    break;
                }
                day.hold_green(&mut green)?;
            }
        }
        let mut ended_green_s = 0;
        if !hold || !day.may_extend(&green) {
            ended_green_s = green.green_s();
            let (next, ended_halting) = next_decision(&mut day, Some(green))?;
            // the ended green's seconds not yet counted, then the next green's so far
            halting = -(ended_halting - halting) - next.interval().network_halting_veh_s;
            green = next;
        } else {
            halting -= green.interval().network_halting_veh_s;
        }
        // `halting` now holds minus the halting vehicle-seconds of the step
        let reward = halting / self.lanes.max(1) as f64;
        let dt = f64::from((day.simulator().time_s() - start_s).max(1));
        let obs = self.features.observe(&day.decision_in(&green));
        if day.done() {
            let run = day.finish()?;
            return Ok(DecisionStep {
                obs,
                reward,
                dt,
                truncated: true,
                episode: Some(run),
                green_s: ended_green_s,
            });
        }
        self.day = Some((day, green));
        Ok(DecisionStep {
            obs,
            reward,
            dt,
            truncated: false,
            episode: None,
            green_s: ended_green_s,
        })
    }
}

/// Ends `ending` (if any) and starts greens at their minimum until one may be extended (or the
/// horizon is reached); returns that green and the ended green's halting vehicle-seconds
/// (with those of any green that ran straight to its end).
fn next_decision<S: Simulator>(
    day: &mut DecisionLoop<S>,
    mut ending: Option<GreenRun>,
) -> Result<(GreenRun, f64), SimError> {
    let mut ended_halting = 0.0;
    loop {
        if let Some(g) = ending.take() {
            ended_halting += day.end_green(g)?.network_halting_veh_s;
        }
        let min_s = f64::from(day.decision().phase_plan().min_green_s);
        let green = day.start_green(min_s, "the extend task")?;
        if day.may_extend(&green) || day.done() {
            return Ok((green, ended_halting));
        }
        ending = Some(green);
    }
}

impl<S: Simulator + Send> SignalTask for ExtendMdp<S> {
    fn obs_dim(&self) -> usize {
        ExtendMdp::obs_dim(self)
    }
    fn reset(&mut self, seed: u64) -> Result<Vec<f32>, SimError> {
        ExtendMdp::reset(self, seed)
    }
    fn step(&mut self, action: f64) -> Result<DecisionStep, SimError> {
        ExtendMdp::step(self, action)
    }
}
