//! Readings into the intersection's state: the session, whole-message checks (sequence,
//! age), then each lane's values through the envelope's checks.

use std::collections::HashSet;

use super::{Handled, Intersection};
use crate::envelope::{LaneState, check_lane};
use crate::reject::Reject;
use crate::schema::{LaneValues, Reading};

impl Intersection {
    /// A message of a new session (the sender restarted): forget its sequence numbers, its
    /// clock, the lanes' values and the green in progress.
    pub(super) fn join_session(&mut self, session: u64, h: &mut Handled) {
        if self.session == Some(session) {
            return;
        }
        if let Some(old) = self.session {
            h.log.push(format!(
                "{}: new session {session} (was {old}): sequence numbers and clock restart",
                self.id
            ));
            self.clock_s = None;
            self.newest_reading = None;
            self.seen_readings.clear();
            self.newest_request = None;
            self.green = None;
            self.last_phase = None;
            self.last_green_end.iter_mut().for_each(|t| *t = None);
            self.fault_at_s = None;
            self.session_rejected = 0;
            self.lanes
                .iter_mut()
                .for_each(|l| *l = LaneState::default());
            self.downstream
                .iter_mut()
                .for_each(|l| *l = LaneState::default());
        }
        self.session = Some(session);
    }

    /// Handles a reading: whole-message checks (sequence, age), then each lane's values.
    pub fn on_reading(&mut self, r: &Reading) -> Handled {
        let mut h = Handled::default();
        self.join_session(r.session, &mut h);
        if let Err(e) = self.check_reading(r) {
            self.reject(&mut h, &e);
            return h;
        }
        if let Some((newest, _)) = self.newest_reading {
            self.stats.readings_missing += r.seq.saturating_sub(newest + 1);
        }
        self.newest_reading = Some((r.seq, r.time_s));
        self.seen_readings.push_back(r.seq);
        if self.seen_readings.len() > 64 {
            self.seen_readings.pop_front();
        }
        self.clock_s = Some(self.clock_s.map_or(r.time_s, |c| c.max(r.time_s)));
        self.stats.readings += 1;
        let mut seen = HashSet::new();
        for v in &r.lanes {
            if let Err(e) = self.take_lane(v, false, &mut seen, r.time_s) {
                self.reject(&mut h, &e);
            }
        }
        for v in &r.downstream {
            if let Err(e) = self.take_lane(v, true, &mut seen, r.time_s) {
                self.reject(&mut h, &e);
            }
        }
        h
    }

    fn check_reading(&self, r: &Reading) -> Result<(), Reject> {
        if self.seen_readings.contains(&r.seq) {
            return Err(Reject::Duplicate(r.seq));
        }
        if let Some((newest, time)) = self.newest_reading
            && (r.seq < newest || r.time_s < time)
        {
            return Err(Reject::OutOfOrder { seq: r.seq, newest });
        }
        if let Some(c) = self.clock_s {
            if r.time_s.saturating_add(self.cfg.max_age_s) < c {
                return Err(Reject::Stale {
                    age_s: c - r.time_s,
                });
            }
            if r.time_s > c.saturating_add(self.cfg.max_ahead_s) {
                return Err(Reject::FromFuture {
                    ahead_s: r.time_s - c,
                });
            }
        }
        if r.lanes.is_empty() {
            return Err(Reject::Empty);
        }
        Ok(())
    }

    fn take_lane(
        &mut self,
        v: &LaneValues,
        outgoing: bool,
        seen: &mut HashSet<(bool, String)>,
        time_s: u32,
    ) -> Result<(), Reject> {
        let index = if outgoing {
            &self.out_index
        } else {
            &self.lane_index
        };
        let Some(&i) = index.get(&v.lane) else {
            return Err(Reject::UnknownLane(v.lane.clone()));
        };
        if !seen.insert((outgoing, v.lane.clone())) {
            return Err(Reject::DuplicateLane(v.lane.clone()));
        }
        let (states, readings, capacity) = if outgoing {
            (
                &mut self.downstream,
                &mut self.out_readings,
                &self.out_capacity_veh,
            )
        } else {
            (&mut self.lanes, &mut self.readings, &self.capacity_veh)
        };
        let state = check_lane(v, capacity[i], &states[i], time_s)?;
        states[i] = state;
        readings[i] = state.reading;
        Ok(())
    }
}
