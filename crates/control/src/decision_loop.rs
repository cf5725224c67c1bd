//! The decision loop, written once: decide at each green start; run the green; run the yellow;
//! next phase of the fixed cycle. [`run_day`] drives it with a [`Controller`]; the learning
//! environment drives it with the policy's actions.

use std::time::Instant;

use greentime_scenario::{SignalPlan, Stage};
use greentime_simulator::{
    HourMetrics, LaneReading, Metrics, MetricsRecorder, SimError, Simulator,
};
use serde::Serialize;

use crate::controllers::{Controller, Decision};

/// One green decision.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GreenRecord {
    /// When the green started, s.
    pub time_s: u32,
    /// The phase served.
    pub phase: usize,
    /// The green run, s.
    pub green_s: u32,
}

/// The result of a day (or a shorter horizon).
#[derive(Debug, Clone, Serialize)]
pub struct DayRun {
    /// The study's metrics over the run.
    pub metrics: Metrics,
    /// The same metrics, hour by hour.
    pub hourly: Vec<HourMetrics>,
    /// Every green, in order.
    pub greens: Vec<GreenRecord>,
}

/// What happened during one decision interval (a green and its yellow).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Interval {
    /// The green actually run, s (clamped and rounded).
    pub green_s: u32,
    /// Seconds simulated in the interval (green + yellow, less if the horizon cut it).
    pub duration_s: u32,
    /// Vehicles that crossed a controlled stop line during the interval.
    pub crossed: u64,
    /// Halting vehicles on the controlled lanes at the interval's end.
    pub halting_end: u32,
    /// Total waiting time on the controlled lanes at the interval's end, s.
    pub waiting_end_s: f64,
    /// The controlled lanes' halting count, summed over the interval's seconds.
    pub halting_sum: f64,
    /// The controlled lanes' waiting time, summed over the interval's seconds, s.
    pub waiting_sum_s: f64,
    /// Sum over the interval's seconds of the network's halting count (the delay metric's
    /// numerator), vehicle-seconds.
    pub network_halting_veh_s: f64,
}

/// A green being run ([`DecisionLoop::start_green`]).
#[derive(Debug, Clone)]
pub struct GreenRun {
    started_s: u32,
    planned_s: u32,
    max_green_s: u32,
    green_s: u32,
    crossed_before: u64,
    interval: Interval,
}

impl GreenRun {
    /// Seconds of green run so far.
    pub fn green_s(&self) -> u32 {
        self.green_s
    }

    /// The interval so far (its sums over the seconds run).
    pub fn interval(&self) -> &Interval {
        &self.interval
    }
}

/// The decision process over a simulator.
pub struct DecisionLoop<S: Simulator> {
    sim: S,
    plan: SignalPlan,
    horizon_s: u32,
    phase: usize,
    last_green_end: Vec<Option<u32>>,
    recorder: MetricsRecorder,
    greens: Vec<GreenRecord>,
    started: Instant,
}

fn totals(readings: &[LaneReading]) -> (u32, f64, u64) {
    readings.iter().fold((0, 0.0, 0), |(h, w, c), r| {
        (h + r.halting, w + r.waiting_s, c + r.crossed)
    })
}

impl<S: Simulator> DecisionLoop<S> {
    /// A loop running `plan` on `sim` until `horizon_s`; [`DecisionLoop::join_program`] joins
    /// the program where it stands before the first decision.
    pub fn new(sim: S, plan: &SignalPlan, horizon_s: u32) -> Self {
        DecisionLoop {
            sim,
            plan: plan.clone(),
            horizon_s,
            phase: 0,
            last_green_end: vec![None; plan.phases.len()],
            recorder: MetricsRecorder::new(),
            greens: Vec::new(),
            started: Instant::now(),
        }
    }

    /// Joins the signal program where it stands at the simulator's current time (SUMO's
    /// `offset`, [`SignalPlan::start_at`]): when that is inside a phase, the rest of its program
    /// green and its transition run first, undecided, and the first decision is the next
    /// phase's. Nothing happens when the program starts a green now (the study's case).
    pub fn join_program(&mut self) -> Result<(), SimError> {
        let start = self.plan.start_at(self.sim.time_s());
        if start.into_s == 0 {
            self.phase = start.phase;
            return Ok(());
        }
        let p = self.plan.phases[start.phase].clone();
        let mut interval = Interval::default();
        let mut into = start.into_s;
        if into < p.program_green_s {
            self.sim.set_signal(&p.green)?;
            let rest = p.program_green_s - into;
            let left = self.horizon_s.saturating_sub(self.sim.time_s());
            self.sim.hold_signal(rest.min(left));
            for _ in 0..rest {
                if self.done() {
                    break;
                }
                self.step(&mut interval)?;
            }
            into = 0;
        } else {
            into -= p.program_green_s;
        }
        self.last_green_end[start.phase] = Some(self.sim.time_s());
        // the transition's stages from where the program stands
        let mut rest = Vec::new();
        for stage in &p.transition {
            if into >= stage.duration_s {
                into -= stage.duration_s;
                continue;
            }
            rest.push(Stage {
                state: stage.state.clone(),
                duration_s: stage.duration_s - into,
            });
            into = 0;
        }
        self.run_transition(&rest, &mut interval)?;
        self.phase = (start.phase + 1) % self.plan.phases.len();
        Ok(())
    }

    /// A copy of the process as it stands — the simulator's whole state, the phase due next and
    /// when each phase last ended — that runs until `horizon_s`, with metrics and green records
    /// of its own from now on. A lookahead controller tries its candidates on forks.
    pub fn fork(&self, horizon_s: u32) -> DecisionLoop<S>
    where
        S: Clone,
    {
        DecisionLoop {
            sim: self.sim.clone(),
            plan: self.plan.clone(),
            horizon_s,
            phase: self.phase,
            last_green_end: self.last_green_end.clone(),
            recorder: MetricsRecorder::new(),
            greens: Vec::new(),
            started: Instant::now(),
        }
    }

    /// The time at which the process ends, s.
    pub fn horizon_s(&self) -> u32 {
        self.horizon_s
    }

    /// The simulator.
    pub fn simulator(&self) -> &S {
        &self.sim
    }

    /// The simulator, to change it between decisions (e.g. resample a fork's future).
    pub fn simulator_mut(&mut self) -> &mut S {
        &mut self.sim
    }

    /// Whether the horizon has been reached.
    pub fn done(&self) -> bool {
        self.sim.time_s() >= self.horizon_s
    }

    /// The decision due now: the phase about to be served and the detector readings.
    pub fn decision(&self) -> Decision<'_> {
        self.decision_at(0)
    }

    /// What a controller sees `green_elapsed_s` into the current phase's green.
    fn decision_at(&self, green_elapsed_s: u32) -> Decision<'_> {
        let now = self.sim.time_s();
        Decision {
            time_s: now,
            phase: self.phase,
            green_elapsed_s,
            readings: self.sim.readings(),
            downstream: self.sim.outgoing_readings(),
            since_last_green_s: self.last_green_end[self.phase].map_or(0.0, |t| f64::from(now - t)),
            plan: &self.plan,
        }
    }

    fn step(&mut self, interval: &mut Interval) -> Result<(), SimError> {
        let t = self.sim.time_s();
        let stats = self.sim.step()?;
        self.recorder.record_step(t, &stats, self.sim.readings());
        interval.network_halting_veh_s += f64::from(stats.halting);
        let (h, w, _) = totals(self.sim.readings());
        interval.duration_s += 1;
        interval.halting_sum += f64::from(h);
        interval.waiting_sum_s += w;
        Ok(())
    }

    /// Runs the current phase's green for `wanted_s` (clamped to the plan's bounds, rounded to
    /// whole steps), then its yellow, and moves on to the next phase. `who` names the decider in
    /// errors.
    pub fn run_green(&mut self, wanted_s: f64, who: &str) -> Result<Interval, SimError> {
        self.run_green_with(wanted_s, who, |_| false)
    }

    /// As [`DecisionLoop::run_green`], then, once the green has run `wanted_s`, asks `extend`
    /// after every further second whether to hold it one more, up to the plan's maximum. The
    /// simulator is promised the signal for the planned part only, then step by step.
    pub fn run_green_with(
        &mut self,
        wanted_s: f64,
        who: &str,
        mut extend: impl FnMut(&Decision<'_>) -> bool,
    ) -> Result<Interval, SimError> {
        let mut green = self.start_green(wanted_s, who)?;
        while self.may_extend(&green) && extend(&self.decision_in(&green)) {
            self.hold_green(&mut green)?;
        }
        self.end_green(green)
    }

    /// Starts the current phase's green and runs its planned part, `wanted_s` clamped to the
    /// plan's bounds and rounded to whole steps (or until the horizon). The green then goes on
    /// second by second with [`DecisionLoop::hold_green`] and ends with
    /// [`DecisionLoop::end_green`].
    pub fn start_green(&mut self, wanted_s: f64, who: &str) -> Result<GreenRun, SimError> {
        let now = self.sim.time_s();
        if !wanted_s.is_finite() {
            return Err(SimError::Invalid(format!(
                "{who} chose a green of {wanted_s} s at t = {now} s; expected a finite duration"
            )));
        }
        let p = &self.plan.phases[self.phase];
        let (min_green_s, max_green_s) = (p.min_green_s, p.max_green_s);
        let planned_s =
            (wanted_s.round() as i64).clamp(i64::from(min_green_s), i64::from(max_green_s)) as u32;
        let green = p.green.clone();
        let (_, _, crossed_before) = totals(self.sim.readings());
        let mut run = GreenRun {
            started_s: now,
            planned_s,
            max_green_s,
            green_s: 0,
            crossed_before,
            interval: Interval::default(),
        };
        self.sim.set_signal(&green)?;
        let left = self.horizon_s.saturating_sub(self.sim.time_s());
        self.sim.hold_signal(planned_s.min(left));
        while run.green_s < planned_s && !self.done() {
            self.step(&mut run.interval)?;
            run.green_s += 1;
        }
        Ok(run)
    }

    /// Whether `green` may go on one more second: it has run all it planned, is below the
    /// plan's maximum, and the horizon is not reached.
    pub fn may_extend(&self, green: &GreenRun) -> bool {
        green.green_s >= green.planned_s && green.green_s < green.max_green_s && !self.done()
    }

    /// What a controller sees now, into `green`.
    pub fn decision_in(&self, green: &GreenRun) -> Decision<'_> {
        self.decision_at(green.green_s)
    }

    /// Holds `green` one more second (check [`DecisionLoop::may_extend`] first).
    pub fn hold_green(&mut self, green: &mut GreenRun) -> Result<(), SimError> {
        self.sim.hold_signal(1);
        self.step(&mut green.interval)?;
        green.green_s += 1;
        Ok(())
    }

    /// Ends `green`: records it, runs the phase's transition and moves on to the next phase.
    pub fn end_green(&mut self, green: GreenRun) -> Result<Interval, SimError> {
        let GreenRun {
            started_s,
            planned_s,
            green_s,
            crossed_before,
            mut interval,
            ..
        } = green;
        // a green cut by the horizon counts as planned
        let green_s = green_s.max(planned_s);
        interval.green_s = green_s;
        self.recorder.record_green(started_s, f64::from(green_s));
        self.greens.push(GreenRecord {
            time_s: started_s,
            phase: self.phase,
            green_s,
        });
        self.last_green_end[self.phase] = Some(self.sim.time_s());
        let transition = self.plan.phases[self.phase].transition.clone();
        self.run_transition(&transition, &mut interval)?;
        let (h, w, crossed) = totals(self.sim.readings());
        interval.crossed = crossed - crossed_before;
        interval.halting_end = h;
        interval.waiting_end_s = w;
        self.phase = (self.phase + 1) % self.plan.phases.len();
        Ok(interval)
    }

    /// Shows the states of a transition (yellow, all-red, ...) for their durations, or until
    /// the horizon.
    fn run_transition(
        &mut self,
        stages: &[Stage],
        interval: &mut Interval,
    ) -> Result<(), SimError> {
        for stage in stages {
            self.sim.set_signal(&stage.state)?;
            let left = self.horizon_s.saturating_sub(self.sim.time_s());
            self.sim.hold_signal(stage.duration_s.min(left));
            for _ in 0..stage.duration_s {
                if self.done() {
                    break;
                }
                self.step(interval)?;
            }
        }
        Ok(())
    }

    /// The metrics so far, ending the simulation (emissions are read at the end).
    pub fn finish(mut self) -> Result<DayRun, SimError> {
        let emissions = self.sim.finish()?;
        Ok(DayRun {
            metrics: self
                .recorder
                .finish(&emissions, self.started.elapsed().as_secs_f64()),
            hourly: self.recorder.hourly(),
            greens: self.greens,
        })
    }
}

/// Runs `controller` on `sim` for `horizon_s` one-second steps and measures the study's metrics.
/// A green or yellow cut by the horizon ends there.
pub fn run_day(
    sim: &mut dyn Simulator,
    plan: &SignalPlan,
    controller: &mut dyn Controller,
    horizon_s: u32,
) -> Result<DayRun, SimError> {
    let (needs, has) = (controller.sensors(), sim.sensors());
    if !has.covers(needs) {
        return Err(SimError::Invalid(format!(
            "controller `{}` needs readings the simulator was started without ({needs:?}; it has {has:?}); start it with those sensors (SumoOptions::sensors, EngineConfig::sensors)",
            controller.name()
        )));
    }
    let mut day = DecisionLoop::new(sim, plan, horizon_s);
    day.join_program()?;
    let who = format!("controller `{}`", controller.name());
    while !day.done() {
        let green = controller.green_s(&day.decision());
        day.run_green_with(green, &who, |d| controller.extend(d))?;
    }
    day.finish()
}
