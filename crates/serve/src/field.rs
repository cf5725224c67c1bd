//! The field rig: a simulated intersection whose detectors publish readings each second, as
//! field sensors would, and whose signal cabinet asks for each decision and applies the
//! command it gets. The cabinet is the offline [`DecisionLoop`] itself (phase order, yellow and
//! all-red as the plan says), so with no faults and the same controller a run decides exactly
//! as `simulate` does.

use std::time::Duration;

use greentime_control::{DayRun, DecisionLoop};
use greentime_scenario::{Scenario, SignalPlan};
use greentime_simulator::{LaneReading, RunTotals, Sensors, SimError, Simulator, StepStats};
use serde::Serialize;

use crate::faults::{Injected, Injector};
use crate::schema::{
    Action, Command, LaneValues, Mode, Num, Outgoing, Reading, Request, RequestKind,
    SCHEMA_VERSION, Uplink,
};

/// The field's connection to `serve`: publish on the field topic, wait for a command.
pub trait Link {
    /// Publishes one message on the intersection's field topic.
    fn send(&mut self, message: Outgoing) -> anyhow::Result<()>;
    /// The command answering request `request_seq`, or `None` when none came within
    /// `timeout`.
    fn command(&mut self, request_seq: u64, timeout: Duration) -> anyhow::Result<Option<Command>>;
}

/// A simulator whose readings, after every step, are queued as reading messages (with the
/// injected faults) to be sent at their release time.
pub struct Sensed<S: Simulator> {
    sim: S,
    id: String,
    lane_ids: Vec<String>,
    out_ids: Vec<String>,
    session: u64,
    seq: u64,
    injector: Injector,
    /// (release time, payload), in release order.
    queue: Vec<(u32, Outgoing)>,
}

impl<S: Simulator> Sensed<S> {
    /// `sim` of intersection `id` on `scenario`, its readings faulted by `injector`; queues
    /// the readings at the simulator's current time.
    pub fn new(sim: S, id: &str, scenario: &Scenario, injector: Injector) -> Sensed<S> {
        let mut s = Sensed {
            sim,
            id: id.to_string(),
            lane_ids: scenario
                .controlled_lane_ids()
                .into_iter()
                .map(String::from)
                .collect(),
            out_ids: scenario
                .outgoing_lane_ids()
                .into_iter()
                .map(String::from)
                .collect(),
            session: session_id(),
            seq: 0,
            injector,
            queue: Vec::new(),
        };
        s.queue_readings();
        s
    }

    fn values(&mut self, id: &str, r: &LaneReading, has: Sensors, outgoing: bool) -> LaneValues {
        let f = self.injector.noise_factor();
        let count = |x: f64| Num::Number((x * f).round());
        let opt = |on: bool, x: f64| (on && x.is_finite()).then_some(Num::Number(x));
        if outgoing {
            return LaneValues {
                lane: id.to_string(),
                halting: Num::Number(0.0),
                vehicles: Some(count(f64::from(r.vehicles))),
                crossed: None,
                waiting_s: None,
                since_detection_s: None,
            };
        }
        // x · 1.0 is x: no noise leaves the value exact
        let waiting = r.waiting_s * f;
        LaneValues {
            lane: id.to_string(),
            halting: count(f64::from(r.halting)),
            vehicles: has.counts.then(|| count(f64::from(r.vehicles))),
            crossed: has.counts.then_some(Num::Number(r.crossed as f64)),
            waiting_s: opt(has.waiting, waiting),
            since_detection_s: opt(has.detectors, r.since_detection_s),
        }
    }

    fn queue_readings(&mut self) {
        let t = self.sim.time_s();
        let has = self.sim.sensors();
        let readings = self.sim.readings().to_vec();
        let outgoing = self.sim.outgoing_readings().to_vec();
        let mut lanes = Vec::with_capacity(readings.len());
        for (i, r) in readings.iter().enumerate() {
            let id = self.lane_ids[i].clone();
            if !self.injector.failed(&id, t) {
                lanes.push(self.values(&id, r, has, false));
            }
        }
        let mut downstream = Vec::new();
        if has.outgoing {
            for (i, r) in outgoing.iter().enumerate() {
                let id = self.out_ids[i].clone();
                downstream.push(self.values(&id, r, has, true));
            }
        }
        let msg = Uplink::Reading(Reading {
            v: SCHEMA_VERSION,
            id: self.id.clone(),
            session: self.session,
            seq: self.seq,
            time_s: t,
            lanes,
            downstream,
        });
        self.seq += 1;
        let release = t + self.injector.faults().delay_s();
        for p in self.injector.payloads(Outgoing::Message(msg)) {
            self.queue.push((release, p));
        }
    }

    /// The messages due by `now_s`, in order.
    pub fn due(&mut self, now_s: u32) -> Vec<Outgoing> {
        let n = self.queue.partition_point(|(t, _)| *t <= now_s);
        self.queue.drain(..n).map(|(_, p)| p).collect()
    }

    /// What the faults injected so far.
    pub fn injected(&self) -> &Injected {
        &self.injector.injected
    }
}

/// A session id: the time now, µs since the Unix epoch (a restarted field gets a new one).
fn session_id() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(1, |d| d.as_micros() as u64)
}

impl<S: Simulator> Simulator for Sensed<S> {
    fn set_signal(&mut self, state: &str) -> Result<(), SimError> {
        self.sim.set_signal(state)
    }
    fn hold_signal(&mut self, steps: u32) {
        self.sim.hold_signal(steps)
    }
    fn step(&mut self) -> Result<StepStats, SimError> {
        let stats = self.sim.step()?;
        self.queue_readings();
        Ok(stats)
    }
    fn time_s(&self) -> u32 {
        self.sim.time_s()
    }
    fn readings(&self) -> &[LaneReading] {
        self.sim.readings()
    }
    fn outgoing_readings(&self) -> &[LaneReading] {
        self.sim.outgoing_readings()
    }
    fn sensors(&self) -> Sensors {
        self.sim.sensors()
    }
    fn finish(&mut self) -> Result<RunTotals, SimError> {
        self.sim.finish()
    }
}

/// The envelope's statistics of a field run.
#[derive(Debug, Clone, Default, Serialize)]
pub struct EnvelopeReport {
    /// Green seconds decided by a fallback (gap-actuated or the program).
    pub fallback_green_s: u64,
    /// Green seconds in all.
    pub green_s: u64,
    /// `fallback_green_s / green_s`.
    pub fallback_share: f64,
    /// Greens decided in each mode.
    pub greens_primary: u64,
    /// Greens decided by the gap-actuated fallback.
    pub greens_gap: u64,
    /// Greens decided by the program fallback.
    pub greens_fixed: u64,
    /// Switches from the primary controller to a fallback, and back.
    pub fallback_entries: u64,
    /// Returns to the primary controller.
    pub fallback_releases: u64,
    /// Messages `serve` rejected (whole or in part), as its last command said.
    pub rejected_messages: u64,
    /// Requests no command answered in time (the cabinet ran the program's green, or ended
    /// the green).
    pub command_timeouts: u64,
    /// The shortest and longest green applied, s.
    pub min_green_applied_s: u32,
    /// The longest green applied, s.
    pub max_green_applied_s: u32,
    /// Greens outside their phase's [min, max] (never, unless cut by the run's end).
    pub greens_out_of_bounds: u64,
    /// What the faults injected.
    pub injected: Injected,
}

/// A field run: the study's metrics (as `simulate` reports them) and the envelope's.
#[derive(Debug, Clone)]
pub struct FieldRun {
    /// The day, as the offline loop measures it.
    pub day: DayRun,
    /// The envelope's statistics.
    pub envelope: EnvelopeReport,
}

/// How long the cabinet waits for a command before it decides alone.
pub const COMMAND_TIMEOUT: Duration = Duration::from_secs(5);

struct Cabinet<'a, L: Link> {
    link: &'a mut L,
    id: String,
    seq: u64,
    timeout: Duration,
    report: EnvelopeReport,
    mode: Mode,
}

impl<L: Link> Cabinet<'_, L> {
    fn ask<S: Simulator>(
        &mut self,
        day: &mut DecisionLoop<Sensed<S>>,
        kind: RequestKind,
        elapsed_s: u32,
    ) -> anyhow::Result<Option<Command>> {
        let now = day.simulator().time_s();
        for p in day.simulator_mut().due(now) {
            self.link.send(p)?;
        }
        let phase = day.decision().phase;
        let seq = self.seq;
        self.seq += 1;
        let session = day.simulator().session;
        let req = Uplink::Request(Request {
            v: SCHEMA_VERSION,
            id: self.id.clone(),
            session,
            seq,
            time_s: now,
            phase,
            kind,
            green_elapsed_s: elapsed_s,
        });
        self.link.send(Outgoing::Message(req))?;
        let cmd = self.link.command(seq, self.timeout)?;
        match &cmd {
            None => self.report.command_timeouts += 1,
            Some(c) => {
                self.report.rejected_messages = c.rejected;
                if c.mode != Mode::Primary {
                    self.mode = c.mode;
                }
            }
        }
        Ok(cmd)
    }
}

/// Runs the field of intersection `id` on `sim` over `link` until the day's horizon: every
/// second its readings go out (faulted by `injector`), at each decision the cabinet asks and
/// applies the answer (on no answer within `timeout`: the program's green, no extension).
pub fn run_field<S: Simulator, L: Link>(
    sim: S,
    scenario: &Scenario,
    id: &str,
    injector: Injector,
    link: &mut L,
    horizon_s: u32,
    timeout: Duration,
) -> anyhow::Result<FieldRun> {
    let plan: &SignalPlan = &scenario.signal;
    let sensed = Sensed::new(sim, id, scenario, injector);
    let mut day = DecisionLoop::new(sensed, plan, horizon_s);
    day.join_program()?;
    let mut cab = Cabinet {
        link,
        id: id.to_string(),
        seq: 0,
        timeout,
        report: EnvelopeReport::default(),
        mode: Mode::Primary,
    };
    let who = format!("serve (intersection `{id}`)");
    let mut last_mode = Mode::Primary;
    while !day.done() {
        cab.mode = Mode::Primary;
        let phase = day.decision().phase;
        let program_s = plan.phases[phase].program_green_s;
        let green_s = match cab.ask(&mut day, RequestKind::Green, 0)? {
            Some(c) if c.action == Action::Green && c.phase == phase => f64::from(c.green_s),
            Some(c) => anyhow::bail!(
                "serve answered a green request for phase {phase} with {:?} for phase {}",
                c.action,
                c.phase
            ),
            None => f64::from(program_s),
        };
        let mut green = day.start_green(green_s, &who)?;
        while day.may_extend(&green) {
            let elapsed = green.green_s();
            match cab.ask(&mut day, RequestKind::Extend, elapsed)? {
                Some(c) if c.action == Action::Extend => day.hold_green(&mut green)?,
                _ => break,
            }
        }
        let run_s = u64::from(green.green_s());
        day.end_green(green)?;
        cab.report.green_s += run_s;
        match cab.mode {
            Mode::Primary => cab.report.greens_primary += 1,
            Mode::Gap => cab.report.greens_gap += 1,
            Mode::Fixed => cab.report.greens_fixed += 1,
        }
        if cab.mode != Mode::Primary {
            cab.report.fallback_green_s += run_s;
        }
        match (last_mode == Mode::Primary, cab.mode == Mode::Primary) {
            (true, false) => cab.report.fallback_entries += 1,
            (false, true) => cab.report.fallback_releases += 1,
            _ => {}
        }
        last_mode = cab.mode;
    }
    let mut report = cab.report;
    let injected = day.simulator().injected().clone();
    let run = day.finish()?;
    report.injected = injected;
    report.fallback_share = if report.green_s > 0 {
        report.fallback_green_s as f64 / report.green_s as f64
    } else {
        0.0
    };
    let horizon_cut = |g: &greentime_control::GreenRecord| g.time_s + g.green_s >= horizon_s;
    report.min_green_applied_s = run.greens.iter().map(|g| g.green_s).min().unwrap_or(0);
    report.max_green_applied_s = run.greens.iter().map(|g| g.green_s).max().unwrap_or(0);
    report.greens_out_of_bounds = run
        .greens
        .iter()
        .filter(|g| {
            let p = &plan.phases[g.phase];
            !(p.min_green_s..=p.max_green_s).contains(&g.green_s) && !horizon_cut(g)
        })
        .count() as u64;
    Ok(FieldRun {
        day: run,
        envelope: report,
    })
}

/// A link straight into an in-process [`crate::Intersection`] (tests, and `serve`-less runs).
pub struct Direct {
    /// The runtime answering.
    pub intersection: crate::Intersection,
    answer: Option<Command>,
    /// Log lines of the runtime.
    pub log: Vec<String>,
}

impl Direct {
    /// A link to `intersection`.
    pub fn new(intersection: crate::Intersection) -> Direct {
        Direct {
            intersection,
            answer: None,
            log: Vec::new(),
        }
    }
}

impl Link for Direct {
    fn send(&mut self, message: Outgoing) -> anyhow::Result<()> {
        let h = match message {
            Outgoing::Message(m) => self.intersection.on_uplink(&m),
            Outgoing::Bytes(b) => self.intersection.on_payload(&b),
        };
        self.log.extend(h.log);
        if let Some(c) = h.command {
            self.answer = Some(c);
        }
        Ok(())
    }
    fn command(&mut self, request_seq: u64, _: Duration) -> anyhow::Result<Option<Command>> {
        Ok(self.answer.take().filter(|c| c.request_seq == request_seq))
    }
}
