//! The study's decision process as a Markov decision process over any [`Simulator`]: one step
//! per green. The study crate's `TrafficEnv` adapts [`SignalEnv`] to the `rl` crate's `Env`,
//! which is what "environment" means elsewhere in the workspace.
//!
//! Observation at a decision (the start of a green): per controlled lane the halting vehicles
//! and their total waiting time, the one-hot of the phase about to be served, and the seconds
//! since that phase's last green ended. (The study's "elapsed time spent in that phase" is
//! always 0 at a green's start, so it is replaced by the time since its last green.) Action:
//! one value in [−1, 1], mapped linearly to the green in the phase's [min, max]. Reward: the
//! study's Eq. 1, once per decision or integrated over the interval's seconds; see
//! [`RewardForm`].

use greentime_simulator::{Sensors, SimError, Simulator};
use serde::{Deserialize, Serialize};

use crate::controllers::Decision;
use crate::decision_loop::{DayRun, DecisionLoop, Interval};
use greentime_scenario::{Phase, SignalPlan};

/// The study's reward ablation presets (experiment 4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RewardPreset {
    /// w_a = w_q = w_w = 0.3.
    Full,
    /// w_w = 0.
    NoWaiting,
    /// w_q = 0.
    NoQueue,
    /// w_q = w_w = 0 (throughput only).
    None,
}

/// How Eq. 1 is turned into per-decision rewards.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RewardForm {
    /// Exactly as the study: once per decision, the queue and waiting terms read at the
    /// interval's end, clipped; the discount is per decision. A return then counts the
    /// penalties once per green whatever its length.
    Study,
    /// Consistent in time: the queue and waiting terms integrated over the interval's seconds
    /// (so a return is the integral of the cost over the day however it is cut into greens),
    /// no clipping, and the discount applied per second (γ^Δt per decision).
    PerSecond,
}

/// Eq. 1: r = w_a·N − w_q·Q/L − w_w·W/(κ·L), clipped to ±clip.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RewardConfig {
    /// w_a, per vehicle that crossed a stop line.
    pub w_throughput: f64,
    /// w_q, per halting vehicle per controlled lane.
    pub w_queue: f64,
    /// w_w, per second of waiting per controlled lane, over κ.
    pub w_waiting: f64,
    /// κ, the waiting time's scale, s.
    pub kappa: f64,
    /// The study form's clip: rewards lie in [−clip, clip].
    pub clip: f64,
    /// How the reward is formed per decision.
    pub form: RewardForm,
}

impl RewardConfig {
    /// The study's weights (0.3 each, κ = 10, clip 100) with a preset's terms removed.
    pub fn preset(preset: RewardPreset, form: RewardForm) -> RewardConfig {
        let (q, w) = match preset {
            RewardPreset::Full => (0.3, 0.3),
            RewardPreset::NoWaiting => (0.3, 0.0),
            RewardPreset::NoQueue => (0.0, 0.3),
            RewardPreset::None => (0.0, 0.0),
        };
        RewardConfig {
            w_throughput: 0.3,
            w_queue: q,
            w_waiting: w,
            kappa: 10.0,
            clip: 100.0,
            form,
        }
    }

    /// The reward of one interval over `lanes` controlled lanes, and the discount exponent
    /// (decisions for the study form, seconds for the per-second form).
    pub fn reward(&self, iv: &Interval, lanes: usize) -> (f64, f64) {
        let l = lanes as f64;
        let throughput = self.w_throughput * iv.crossed as f64;
        match self.form {
            RewardForm::Study => {
                let penalty = self.w_queue * f64::from(iv.halting_end) / l
                    + self.w_waiting * iv.waiting_end_s / (self.kappa * l);
                ((throughput - penalty).clamp(-self.clip, self.clip), 1.0)
            }
            RewardForm::PerSecond => {
                let penalty = self.w_queue * iv.halting_sum / l
                    + self.w_waiting * iv.waiting_sum_s / (self.kappa * l);
                (throughput - penalty, f64::from(iv.duration_s.max(1)))
            }
        }
    }
}

/// The outcome of one decision: the green run, its reward, and the next observation.
#[derive(Debug, Clone)]
pub struct DecisionStep {
    /// The observation of the next decision.
    pub obs: Vec<f32>,
    /// The reward of the interval just run.
    pub reward: f64,
    /// Discount exponent of this transition (see [`RewardConfig::reward`]).
    pub dt: f64,
    /// The horizon was reached (a time limit: bootstrap, do not treat as terminal).
    pub truncated: bool,
    /// The finished day's metrics, on the last step of an episode.
    pub episode: Option<DayRun>,
    /// The green run, s.
    pub green_s: u32,
}

/// A decision task PPO can learn: the study's green durations ([`SignalEnv`]) or the extend
/// task ([`crate::extend_mdp::ExtendMdp`]). One episode is one run of the decision loop.
pub trait SignalTask: Send {
    /// Size of the observation (constant).
    fn obs_dim(&self) -> usize;
    /// Starts a new episode on a fresh simulation with `seed`; returns the first observation.
    fn reset(&mut self, seed: u64) -> Result<Vec<f32>, SimError>;
    /// Applies one action and runs to the next decision.
    fn step(&mut self, action: f64) -> Result<DecisionStep, SimError>;
}

impl<S: Simulator + Send> SignalTask for SignalEnv<S> {
    fn obs_dim(&self) -> usize {
        SignalEnv::obs_dim(self)
    }
    fn reset(&mut self, seed: u64) -> Result<Vec<f32>, SimError> {
        SignalEnv::reset(self, seed)
    }
    fn step(&mut self, action: f64) -> Result<DecisionStep, SimError> {
        SignalEnv::step(self, action)
    }
}

/// The readings the observation and the reward use beyond the halting counts.
pub const ENV_SENSORS: Sensors = Sensors {
    waiting: true,
    counts: true,
    detectors: false,
    outgoing: false,
    approach: false,
};

/// Builds the simulator of an episode from its seed.
pub type SimFactory<S> = Box<dyn FnMut(u64) -> Result<S, SimError> + Send>;

/// The environment.
pub struct SignalEnv<S: Simulator> {
    factory: SimFactory<S>,
    plan: SignalPlan,
    horizon_s: u32,
    reward: RewardConfig,
    lanes: usize,
    day: Option<DecisionLoop<S>>,
}

impl<S: Simulator> SignalEnv<S> {
    /// The process on simulators built by `factory`, for `plan` with `lanes` controlled lanes;
    /// each episode lasts `horizon_s`.
    pub fn new(
        factory: SimFactory<S>,
        plan: &SignalPlan,
        lanes: usize,
        horizon_s: u32,
        reward: RewardConfig,
    ) -> Self {
        SignalEnv {
            factory,
            plan: plan.clone(),
            horizon_s,
            reward,
            lanes,
            day: None,
        }
    }

    /// Observation size: 2 per controlled lane, one per phase, one elapsed-time feature.
    pub fn obs_dim(&self) -> usize {
        observation_dim(self.lanes, self.plan.phases.len())
    }

    /// Starts a new episode on a fresh simulation with `seed`.
    pub fn reset(&mut self, seed: u64) -> Result<Vec<f32>, SimError> {
        let day = start_episode(
            &mut self.factory,
            seed,
            ENV_SENSORS,
            "the environment observes waiting times and rewards stop-line crossings",
            &self.plan,
            self.horizon_s,
        )?;
        let obs = observe(&day);
        self.day = Some(day);
        Ok(obs)
    }

    /// Applies `action` (clipped to [−1, 1]) as the green of the phase due.
    pub fn step(&mut self, action: f64) -> Result<DecisionStep, SimError> {
        let day = self
            .day
            .as_mut()
            .ok_or_else(|| SimError::Invalid("step before reset".into()))?;
        let green = action_to_green(action, &self.plan.phases[day.decision().phase]);
        let iv = day.run_green(green, "the policy")?;
        let (reward, dt) = self.reward.reward(&iv, self.lanes);
        if day.done() {
            let obs = observe(day);
            let run = self.day.take().expect("present").finish()?;
            return Ok(DecisionStep {
                obs,
                reward,
                dt,
                truncated: true,
                episode: Some(run),
                green_s: iv.green_s,
            });
        }
        Ok(DecisionStep {
            obs: observe(day),
            reward,
            dt,
            truncated: false,
            episode: None,
            green_s: iv.green_s,
        })
    }
}

/// An episode's decision loop on a fresh simulator from `factory`, joined to the program; an
/// error naming `why` when the simulator lacks the `needs` readings.
pub(crate) fn start_episode<S: Simulator>(
    factory: &mut SimFactory<S>,
    seed: u64,
    needs: Sensors,
    why: &str,
    plan: &SignalPlan,
    horizon_s: u32,
) -> Result<DecisionLoop<S>, SimError> {
    let sim = factory(seed)?;
    if !sim.sensors().covers(needs) {
        return Err(SimError::Invalid(format!(
            "{why}, which the simulator was started without (it has {:?}); start it with {needs:?}",
            sim.sensors()
        )));
    }
    let mut day = DecisionLoop::new(sim, plan, horizon_s);
    day.join_program()?;
    Ok(day)
}

/// Observation size for `lanes` controlled lanes and `phases` phases.
pub fn observation_dim(lanes: usize, phases: usize) -> usize {
    2 * lanes + phases + 1
}

/// Maps an action in [−1, 1] (clipped) to a green in the phase's [min, max] s.
pub fn action_to_green(action: f64, phase: &Phase) -> f64 {
    let a = if action.is_finite() {
        action.clamp(-1.0, 1.0)
    } else {
        0.0
    };
    let (lo, hi) = (f64::from(phase.min_green_s), f64::from(phase.max_green_s));
    lo + (a + 1.0) / 2.0 * (hi - lo)
}

/// The observation of the decision due.
pub fn observe<S: Simulator>(day: &DecisionLoop<S>) -> Vec<f32> {
    observation(&day.decision())
}

/// The observation of a decision: per controlled lane (halting, waiting s), the phase one-hot,
/// and the seconds since that phase's last green ended.
pub fn observation(d: &Decision<'_>) -> Vec<f32> {
    let mut obs = Vec::with_capacity(observation_dim(d.readings.len(), d.plan.phases.len()));
    for r in d.readings {
        obs.push(r.halting as f32);
        obs.push(r.waiting_s as f32);
    }
    for p in 0..d.plan.phases.len() {
        obs.push(if p == d.phase { 1.0 } else { 0.0 });
    }
    obs.push(d.since_last_green_s as f32);
    obs
}

#[cfg(test)]
mod tests {
    use super::*;

    fn iv() -> Interval {
        Interval {
            green_s: 30,
            duration_s: 33,
            crossed: 40,
            halting_end: 24,
            waiting_end_s: 600.0,
            halting_sum: 33.0 * 20.0,
            waiting_sum_s: 33.0 * 500.0,
            network_halting_veh_s: 0.0,
        }
    }

    #[test]
    fn eq1_by_hand() {
        let r = RewardConfig::preset(RewardPreset::Full, RewardForm::Study);
        // 0.3·40 − 0.3·24/12 − 0.3·600/(10·12) = 12 − 0.6 − 1.5
        let (x, dt) = r.reward(&iv(), 12);
        assert!((x - 9.9).abs() < 1e-12 && dt == 1.0, "{x}");
        let r = RewardConfig::preset(RewardPreset::NoQueue, RewardForm::Study);
        assert!((r.reward(&iv(), 12).0 - 10.5).abs() < 1e-12);
        let r = RewardConfig::preset(RewardPreset::None, RewardForm::Study);
        assert!((r.reward(&iv(), 12).0 - 12.0).abs() < 1e-12);
        // clipping
        let big = Interval {
            waiting_end_s: 1e6,
            ..iv()
        };
        assert_eq!(
            RewardConfig::preset(RewardPreset::Full, RewardForm::Study)
                .reward(&big, 12)
                .0,
            -100.0
        );
        // per second: 12 − 0.3·660/12 − 0.3·16500/120 = 12 − 16.5 − 41.25
        let r = RewardConfig::preset(RewardPreset::Full, RewardForm::PerSecond);
        let (x, dt) = r.reward(&iv(), 12);
        assert!(
            (x - (12.0 - 16.5 - 41.25)).abs() < 1e-9 && dt == 33.0,
            "{x}"
        );
    }

    #[test]
    fn action_maps_to_green_bounds() {
        let plan = greentime_scenario::Scenario::default_scenario().signal;
        let p = &plan.phases[0];
        assert_eq!(action_to_green(-1.0, p), 15.0);
        assert_eq!(action_to_green(1.0, p), 60.0);
        assert_eq!(action_to_green(0.0, p), 37.5);
        assert_eq!(action_to_green(7.0, p), 60.0);
        assert_eq!(action_to_green(f64::NAN, p), 37.5);
        let mut short = p.clone();
        (short.min_green_s, short.max_green_s) = (6, 20);
        assert_eq!(action_to_green(-1.0, &short), 6.0);
        assert_eq!(action_to_green(0.0, &short), 13.0);
    }
}
