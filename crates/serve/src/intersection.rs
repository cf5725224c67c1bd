//! One intersection's runtime: a synchronous state machine fed the field's messages in order.
//! Readings update the lanes' last good values; each request is answered with a command from
//! the configured controller or, when the envelope says so, from the fallback chain
//! (gap-actuated on the detectors still alive, then the fixed-time program). The cabinet runs
//! the signal program (phase order, yellow and all-red in full); the commands only size greens,
//! always within the phase's [min, max].

use std::collections::{BTreeMap, HashMap, VecDeque};
use std::panic::{AssertUnwindSafe, catch_unwind};

use greentime_control::{Controller, Decision, GapActuated};
use greentime_scenario::{Scenario, SignalPlan};
use greentime_simulator::{LaneReading, Sensors};
use serde::Serialize;

mod intake;

use crate::envelope::{EnvelopeConfig, Health, LaneState, capacity_of, health};
use crate::reject::Reject;
use crate::schema::{Action, Command, Mode, Request, RequestKind, SCHEMA_VERSION, Uplink};

/// Counters of one intersection, as the metrics report them.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Stats {
    /// Readings accepted (whole or in part).
    pub readings: u64,
    /// Readings never received (gaps in their sequence numbers).
    pub readings_missing: u64,
    /// Requests answered.
    pub requests: u64,
    /// Commands sent, by mode.
    pub commands: BTreeMap<Mode, u64>,
    /// Rejections, by kind.
    pub rejected: BTreeMap<&'static str, u64>,
    /// Switches from the primary controller to a fallback.
    pub fallback_entries: u64,
    /// Returns to the primary controller.
    pub fallback_releases: u64,
    /// Green seconds decided, by the mode that decided each green.
    pub green_s: BTreeMap<Mode, u64>,
    /// Panics and non-finite answers of the primary controller.
    pub controller_errors: u64,
    /// Requests for a phase other than the one due next in the plan's order.
    pub phase_skips: u64,
    /// The shortest and longest green commanded, s.
    pub green_range_s: Option<(u32, u32)>,
}

/// The green being run, as the commands left it.
#[derive(Debug, Clone, Copy)]
struct Green {
    phase: usize,
    started_s: u32,
    length_s: u32,
    mode: Mode,
}

/// What handling one message gave.
#[derive(Debug, Default)]
pub struct Handled {
    /// The command to publish, for a request.
    pub command: Option<Command>,
    /// Log lines (rejections with their reasons, fallback switches).
    pub log: Vec<String>,
}

/// One intersection's runtime.
pub struct Intersection {
    id: String,
    plan: SignalPlan,
    lane_ids: Vec<String>,
    lane_index: HashMap<String, usize>,
    out_index: HashMap<String, usize>,
    capacity_veh: Vec<f64>,
    out_capacity_veh: Vec<f64>,
    controller: Box<dyn Controller + Send>,
    controller_name: String,
    needs: Sensors,
    cfg: EnvelopeConfig,
    lanes: Vec<LaneState>,
    downstream: Vec<LaneState>,
    readings: Vec<LaneReading>,
    out_readings: Vec<LaneReading>,
    session: Option<u64>,
    clock_s: Option<u32>,
    newest_reading: Option<(u64, u32)>,
    seen_readings: VecDeque<u64>,
    newest_request: Option<u64>,
    green: Option<Green>,
    last_phase: Option<usize>,
    last_green_end: Vec<Option<u32>>,
    fault_at_s: Option<u32>,
    mode: Mode,
    command_seq: u64,
    session_rejected: u64,
    stats: Stats,
    recent: VecDeque<Command>,
}

/// Commands kept for the HTTP API.
const RECENT_COMMANDS: usize = 64;

impl Intersection {
    /// The runtime of intersection `id` on `scenario`'s signal plan and lanes, deciding with
    /// `controller`.
    pub fn new(
        id: &str,
        scenario: &Scenario,
        controller: Box<dyn Controller + Send>,
        cfg: EnvelopeConfig,
    ) -> Intersection {
        let lane_ids: Vec<String> = scenario
            .controlled_lane_ids()
            .into_iter()
            .map(String::from)
            .collect();
        let out_ids: Vec<String> = scenario
            .outgoing_lane_ids()
            .into_iter()
            .map(String::from)
            .collect();
        let len = |l: usize| scenario.net.lanes[l].length_m;
        let n = lane_ids.len();
        let m = out_ids.len();
        Intersection {
            id: id.to_string(),
            plan: scenario.signal.clone(),
            lane_index: lane_ids.iter().cloned().zip(0..).collect(),
            out_index: out_ids.iter().cloned().zip(0..).collect(),
            capacity_veh: scenario
                .controlled_lanes
                .iter()
                .map(|&l| capacity_of(len(l)))
                .collect(),
            out_capacity_veh: scenario
                .outgoing_lanes
                .iter()
                .map(|&l| capacity_of(len(l)))
                .collect(),
            lane_ids,
            controller_name: controller.name(),
            needs: controller.sensors(),
            controller,
            cfg,
            lanes: vec![LaneState::default(); n],
            downstream: vec![LaneState::default(); m],
            readings: vec![LaneReading::default(); n],
            out_readings: vec![LaneReading::default(); m],
            session: None,
            clock_s: None,
            newest_reading: None,
            seen_readings: VecDeque::new(),
            newest_request: None,
            green: None,
            last_phase: None,
            last_green_end: vec![None; scenario.signal.phases.len()],
            fault_at_s: None,
            mode: Mode::Primary,
            command_seq: 0,
            session_rejected: 0,
            stats: Stats::default(),
            recent: VecDeque::new(),
        }
    }

    /// The intersection's id.
    pub fn id(&self) -> &str {
        &self.id
    }

    /// The primary controller's name.
    pub fn controller_name(&self) -> &str {
        &self.controller_name
    }

    /// The counters.
    pub fn stats(&self) -> &Stats {
        &self.stats
    }

    /// The mode of the last decision.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The intersection's clock: the latest time a message gave, s.
    pub fn clock_s(&self) -> Option<u32> {
        self.clock_s
    }

    /// The latest commands, oldest first.
    pub fn recent_commands(&self) -> impl Iterator<Item = &Command> {
        self.recent.iter()
    }

    /// Handles one payload of the intersection's field topic.
    pub fn on_payload(&mut self, payload: &[u8]) -> Handled {
        match Uplink::parse(payload, &self.id) {
            Ok(Uplink::Reading(r)) => self.on_reading(&r),
            Ok(Uplink::Request(r)) => self.on_request(&r),
            Err(e) => {
                let mut h = Handled::default();
                self.reject(&mut h, &e);
                h
            }
        }
    }

    /// Handles a message already parsed (an in-process sender): as [`Intersection::on_payload`]
    /// without the JSON.
    pub fn on_uplink(&mut self, message: &Uplink) -> Handled {
        match message {
            Uplink::Reading(r) => self.on_reading(r),
            Uplink::Request(r) => self.on_request(r),
        }
    }

    fn reject(&mut self, h: &mut Handled, e: &Reject) {
        *self.stats.rejected.entry(e.kind()).or_default() += 1;
        self.session_rejected += 1;
        h.log
            .push(format!("{}: rejected ({}): {e}", self.id, e.kind()));
    }

    fn check_request(&self, r: &Request) -> Result<(), Reject> {
        if let Some(newest) = self.newest_request {
            if r.seq == newest {
                return Err(Reject::Duplicate(r.seq));
            }
            if r.seq < newest {
                return Err(Reject::OutOfOrder { seq: r.seq, newest });
            }
        }
        let Some(p) = self.plan.phases.get(r.phase) else {
            return Err(Reject::UnknownPhase(r.phase));
        };
        if r.green_elapsed_s > p.max_green_s {
            return Err(Reject::ElapsedBeyondMax(r.green_elapsed_s));
        }
        Ok(())
    }

    /// Answers a request: the command, from the primary controller or the fallback chain.
    pub fn on_request(&mut self, r: &Request) -> Handled {
        let mut h = Handled::default();
        self.join_session(r.session, &mut h);
        if let Err(e) = self.check_request(r) {
            self.reject(&mut h, &e);
            return h;
        }
        self.newest_request = Some(r.seq);
        let now = r.time_s;
        self.clock_s = Some(self.clock_s.map_or(now, |c| c.max(now)));
        self.stats.requests += 1;
        let hl = health(
            &self.lanes,
            &self.downstream,
            &self.lane_ids,
            now,
            self.cfg.max_age_s,
            self.needs,
        );
        let (action, green_s, mode, reasons) = match r.kind {
            RequestKind::Green => self.start_green(r, now, &hl, &mut h),
            RequestKind::Extend => self.extend_green(r, now, &hl, &mut h),
        };
        self.command_seq += 1;
        *self.stats.commands.entry(mode).or_default() += 1;
        let command = Command {
            v: SCHEMA_VERSION,
            id: self.id.clone(),
            seq: self.command_seq,
            request_seq: r.seq,
            time_s: now,
            phase: r.phase,
            action,
            green_s,
            mode,
            reasons,
            rejected: self.session_rejected,
        };
        self.recent.push_back(command.clone());
        if self.recent.len() > RECENT_COMMANDS {
            self.recent.pop_front();
        }
        h.command = Some(command);
        h
    }

    /// Ends the green in `self.green`, `length_s` long: counts it, notes when it ended.
    fn close_green(&mut self, g: Green) {
        *self.stats.green_s.entry(g.mode).or_default() += u64::from(g.length_s);
        self.last_green_end[g.phase] = Some(g.started_s + g.length_s);
        self.green = None;
    }

    /// The mode the detectors and the controller allow for `phase` now, with the reasons of a
    /// fallback.
    fn allowed_mode(&mut self, phase: usize, now: u32, hl: &Health) -> (Mode, Vec<String>) {
        let mut reasons = hl.reasons.clone();
        if !hl.complete {
            self.fault_at_s = Some(now);
        } else if let Some(f) = self.fault_at_s
            && now < f.saturating_add(self.cfg.recover_s)
        {
            reasons.push(format!("recovering since t = {f} s"));
        }
        if reasons.is_empty() {
            return (Mode::Primary, reasons);
        }
        (self.fallback_mode(phase, hl), reasons)
    }

    /// Gap-actuated when a lane the phase serves has a live detector, else the program.
    fn fallback_mode(&self, phase: usize, hl: &Health) -> Mode {
        let live = self.plan.phases[phase]
            .served_lanes
            .iter()
            .any(|&l| hl.alive[l] && self.lanes[l].has.detectors);
        if live { Mode::Gap } else { Mode::Fixed }
    }

    fn note_mode(&mut self, mode: Mode, now: u32, reasons: &[String], h: &mut Handled) {
        if mode == self.mode {
            return;
        }
        if self.mode == Mode::Primary {
            self.stats.fallback_entries += 1;
        }
        if mode == Mode::Primary {
            self.stats.fallback_releases += 1;
            h.log.push(format!(
                "{}: t = {now} s: back to the primary controller",
                self.id
            ));
        } else {
            h.log.push(format!(
                "{}: t = {now} s: fallback to {}: {}",
                self.id,
                mode.as_str(),
                reasons.join(", ")
            ));
        }
        self.mode = mode;
    }

    fn controller_failed(&mut self, now: u32, what: &str, h: &mut Handled) {
        self.stats.controller_errors += 1;
        self.fault_at_s = Some(now);
        h.log.push(format!(
            "{}: t = {now} s: controller `{}` {what}",
            self.id, self.controller_name
        ));
    }

    fn start_green(
        &mut self,
        r: &Request,
        now: u32,
        hl: &Health,
        h: &mut Handled,
    ) -> (Action, u32, Mode, Vec<String>) {
        let n = self.plan.phases.len();
        if let Some(g) = self.green {
            self.close_green(g);
        }
        if self.last_phase.is_some_and(|p| (p + 1) % n != r.phase) {
            self.stats.phase_skips += 1;
        }
        self.last_phase = Some(r.phase);
        let (mut mode, mut reasons) = self.allowed_mode(r.phase, now, hl);
        let p = &self.plan.phases[r.phase];
        let (min_s, max_s, program_s) = (p.min_green_s, p.max_green_s, p.program_green_s);
        let wanted = match mode {
            Mode::Primary => {
                let d = Decision {
                    time_s: now,
                    phase: r.phase,
                    green_elapsed_s: 0,
                    readings: &self.readings,
                    downstream: &self.out_readings,
                    since_last_green_s: self.last_green_end[r.phase]
                        .map_or(0.0, |t| f64::from(now.saturating_sub(t))),
                    plan: &self.plan,
                };
                let controller = &mut self.controller;
                match catch_unwind(AssertUnwindSafe(|| controller.green_s(&d))) {
                    Ok(g) if g.is_finite() => Some(g),
                    Ok(g) => {
                        self.controller_failed(now, &format!("chose a green of {g} s"), h);
                        None
                    }
                    Err(_) => {
                        self.controller_failed(now, "panicked", h);
                        None
                    }
                }
            }
            _ => None,
        };
        let wanted = match wanted {
            Some(g) => g,
            None => {
                if mode == Mode::Primary {
                    mode = self.fallback_mode(r.phase, hl);
                    reasons.push("controller error".into());
                }
                match mode {
                    Mode::Gap => f64::from(min_s),
                    _ => f64::from(program_s),
                }
            }
        };
        self.note_mode(mode, now, &reasons, h);
        // the envelope: the phase's bounds, whole seconds (as the offline loop clamps)
        let planned = (wanted.round() as i64).clamp(i64::from(min_s), i64::from(max_s)) as u32;
        self.stats.green_range_s = Some(match self.stats.green_range_s {
            None => (planned, planned),
            Some((lo, hi)) => (lo.min(planned), hi.max(planned)),
        });
        self.green = Some(Green {
            phase: r.phase,
            started_s: now,
            length_s: planned,
            mode,
        });
        (Action::Green, planned, mode, reasons)
    }

    fn extend_green(
        &mut self,
        r: &Request,
        now: u32,
        hl: &Health,
        h: &mut Handled,
    ) -> (Action, u32, Mode, Vec<String>) {
        let max_s = self.plan.phases[r.phase].max_green_s;
        let elapsed = r.green_elapsed_s;
        // a green this runtime did not start (it restarted, or missed the request): adopt it
        let mut g = match self.green {
            Some(g) if g.phase == r.phase => g,
            _ => {
                let (mode, _) = self.allowed_mode(r.phase, now, hl);
                let mode = if mode == Mode::Primary {
                    self.fallback_mode(r.phase, hl)
                } else {
                    mode
                };
                Green {
                    phase: r.phase,
                    started_s: now.saturating_sub(elapsed),
                    length_s: elapsed,
                    mode,
                }
            }
        };
        g.length_s = elapsed;
        // within a green the mode only degrades
        let mut reasons = Vec::new();
        if g.mode == Mode::Primary && !hl.complete {
            self.fault_at_s = Some(now);
            g.mode = self.fallback_mode(r.phase, hl);
            reasons = hl.reasons.clone();
        }
        if g.mode == Mode::Gap && self.fallback_mode(r.phase, hl) == Mode::Fixed {
            g.mode = Mode::Fixed;
        }
        let mut extend = false;
        if elapsed < max_s {
            if g.mode == Mode::Primary {
                let d = Decision {
                    time_s: now,
                    phase: r.phase,
                    green_elapsed_s: elapsed,
                    readings: &self.readings,
                    downstream: &self.out_readings,
                    since_last_green_s: self.last_green_end[r.phase]
                        .map_or(0.0, |t| f64::from(now.saturating_sub(t))),
                    plan: &self.plan,
                };
                let controller = &mut self.controller;
                match catch_unwind(AssertUnwindSafe(|| controller.extend(&d))) {
                    Ok(e) => extend = e,
                    Err(_) => {
                        self.controller_failed(now, "panicked", h);
                        g.mode = self.fallback_mode(r.phase, hl);
                        reasons.push("controller error".into());
                    }
                }
            }
            if g.mode == Mode::Gap {
                extend = self.gap_extends(r.phase, now, elapsed, hl);
            }
        }
        if g.mode != Mode::Primary && reasons.is_empty() {
            reasons = hl.reasons.clone();
            if reasons.is_empty() {
                // the readings came back within the green: its fallback stays to the end
                reasons.push("fallback for the rest of the green".into());
            }
        }
        self.note_mode(g.mode, now, &reasons, h);
        if extend {
            g.length_s = elapsed + 1;
            self.green = Some(g);
            (Action::Extend, elapsed + 1, g.mode, reasons)
        } else {
            self.close_green(g);
            (Action::End, elapsed, g.mode, reasons)
        }
    }

    /// The gap-actuated rule on the live detectors only: a dead lane never extends.
    fn gap_extends(&self, phase: usize, now: u32, elapsed: u32, hl: &Health) -> bool {
        let readings: Vec<LaneReading> = self
            .readings
            .iter()
            .zip(&hl.alive)
            .map(|(r, &alive)| LaneReading {
                since_detection_s: if alive {
                    r.since_detection_s
                } else {
                    f64::INFINITY
                },
                ..*r
            })
            .collect();
        let d = Decision {
            time_s: now,
            phase,
            green_elapsed_s: elapsed,
            readings: &readings,
            downstream: &self.out_readings,
            since_last_green_s: 0.0,
            plan: &self.plan,
        };
        let mut gap = GapActuated {
            max_gap_s: self.cfg.max_gap_s,
        };
        gap.extend(&d)
    }
}
