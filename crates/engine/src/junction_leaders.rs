//! Foes inside the junction as leaders (SUMO's `checkLinkLeader`, `MSLink::getLeaderInfo`,
//! `MSVehicle::isLeader`, `adaptToJunctionLeader`): a vehicle whose look-ahead reaches a link
//! out of an internal lane treats the vehicles on the internal lanes crossing its own as
//! leaders at the crossing point — or, after an internal junction, at the internal junction —
//! unless it entered the junction first and has the right of way there.

use std::cell::RefCell;

use crate::approach::LinkPlanner;
use crate::engine::Engine;
use crate::krauss::{HALTING_SPEED_MPS, Krauss, MinMax2, POSITION_EPS};
use crate::right_of_way::LinkId;
use crate::vehicle::Vehicle;

/// "Not set" for the entry times, ms.
pub(crate) const NEVER_MS: i64 = i64::MAX;

/// When a vehicle entered the junction, ms (SUMO's `myJunctionEntryTime`,
/// `myJunctionEntryTimeNeverYield`, `myJunctionConflictEntryTime`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct EntryTimes {
    pub(crate) entry_ms: i64,
    pub(crate) never_yield_ms: i64,
    pub(crate) conflict_ms: i64,
}

impl Default for EntryTimes {
    fn default() -> Self {
        EntryTimes {
            entry_ms: NEVER_MS,
            never_yield_ms: NEVER_MS,
            conflict_ms: NEVER_MS,
        }
    }
}

/// The junction entry times of every vehicle, indexed by name.
pub(crate) type EntryBook = RefCell<Vec<EntryTimes>>;

/// A foe found on a crossing lane.
struct JunctionLeader<'a> {
    veh: &'a Vehicle,
    foe_lane: usize,
    gap_m: f64,
    /// Distance to the crossing, or −1 when the ego must stop as soon as it can.
    dist_to_crossing_m: f64,
    in_the_way: bool,
}

impl Engine {
    fn entry_of(&self, veh: &Vehicle) -> EntryTimes {
        self.entry_times
            .borrow()
            .get(veh.name as usize)
            .copied()
            .unwrap_or_default()
    }

    /// Records the links `veh` passed moving from its path's lane `from_idx` to `to_idx`.
    pub(crate) fn note_junction_entry(&self, veh: &Vehicle, from_idx: usize, to_idx: usize) {
        let path = &self.paths[veh.path as usize];
        let now_ms = i64::from(self.time_s) * 1000;
        let mut book = self.entry_times.borrow_mut();
        let n = veh.name as usize;
        if book.len() <= n {
            book.resize(n + 1, EntryTimes::default());
        }
        let e = &mut book[n];
        for k in from_idx..to_idx {
            let l = path.links[k];
            let link = &self.row().links[l];
            let from_internal = self.lanes[link.from].internal;
            let entry = !from_internal && self.lanes[link.next].internal;
            if entry {
                e.entry_ms = now_ms;
                e.never_yield_ms = now_ms;
            }
            if !link.cont && (entry || (from_internal && link.at_internal_junction())) {
                e.conflict_ms = now_ms;
                e.entry_ms = e.never_yield_ms;
            }
            if from_internal && !self.lanes[link.next].internal {
                *e = EntryTimes::default();
            }
        }
    }

    /// Forgets that `veh` entered the junction (it yields: SUMO resets the times when a
    /// vehicle inside the junction does not ask to pass its next link).
    pub(crate) fn yield_junction_entry(&self, veh: &Vehicle) {
        if let Some(e) = self.entry_times.borrow_mut().get_mut(veh.name as usize) {
            e.entry_ms = NEVER_MS;
            e.conflict_ms = NEVER_MS;
        }
    }

    /// `checkLinkLeader` at link `l` (out of an internal lane), `seen` from the ego's front to
    /// the end of that lane: lowers the running bound `v_pos`, the speed at the link and its
    /// wait speed for the foes on crossing lanes; may withdraw the link's request.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(crate) fn adapt_to_junction_leaders<const MIXED: bool>(
        &self,
        p: &mut LinkPlanner<'_>,
        me: &Vehicle,
        ego_lane: usize,
        l: LinkId,
        seen: f64,
        v_pos: &mut f64,
        v_wait: &mut f64,
        request: &mut bool,
    ) {
        let t = self.type_of::<MIXED>(me);
        let v = me.speed_mps;
        let row = self.row();
        let link = &row.links[l];
        let lane = link.from;
        let lane_len = self.lanes[lane].length_m;
        let is_internal = |x: usize| self.lanes[x].internal;
        self.link_leaders::<MIXED>(me, ego_lane, l, seen, |ll| {
            if !(ll.in_the_way || self.is_leader(me, ego_lane, l, &ll)) {
                return;
            }
            let leader = ll.veh;
            let gap = ll.gap_m;
            let mut vsafe = if gap >= 0.0 {
                self.follow::<MIXED>(t, gap, v, leader)
            } else {
                t.stop_speed(seen - lane_len - POSITION_EPS, v)
            };
            let dtc = ll.dist_to_crossing_m;
            if dtc >= 0.0 {
                let v_stop = t.stop_speed(dtc - t.min_gap_m, v);
                if gap == f64::MIN {
                    vsafe = vsafe.max2(v_stop);
                } else {
                    let leader_dist = dtc - gap;
                    let past_s = leader_dist / leader.speed_mps.max2(HALTING_SPEED_MPS);
                    let v_final = v.max2(2.0 * (dtc - t.min_gap_m) / past_s - v);
                    let v2 = v + (v_final - v) / past_s;
                    vsafe = vsafe.max2(v2.min2(v_stop));
                }
            }
            if let Some(last) = p.last_mut() {
                last.adapt_leave_speed(vsafe);
            }
            *v_pos = v_pos.min2(vsafe);
            p.v_link_pass = p.v_link_pass.min2(vsafe);
            if let Some(last) = p.last() {
                *v_pos = v_pos.max2(last.v_wait);
            }
            if *v_pos < HALTING_SPEED_MPS {
                let ego_normal = row.normal_before(is_internal, ego_lane);
                let foe_pred = row.before[ll.foe_lane];
                let waited_long = leader.waiting_s > 5.0;
                let same_origin = foe_pred.map(|f| row.normal_before(is_internal, f))
                    == Some(ego_normal)
                    || foe_pred == Some(ego_lane);
                if same_origin || waited_long {
                    *request = false;
                    if foe_pred == Some(ego_lane)
                        && let Some(last) = p.last_mut()
                    {
                        last.request = false;
                    }
                }
            }
        });
        *v_wait = v_wait.min2(*v_pos);
    }

    /// `MSLink::getLeaderInfo` for the ego `me` at link `l`, `dist` before the end of its lane:
    /// hands each leader to `found`, in SUMO's order (no list is built).
    #[inline(always)]
    fn link_leaders<'e, const MIXED: bool>(
        &'e self,
        me: &Vehicle,
        ego_lane: usize,
        l: LinkId,
        dist: f64,
        mut found: impl FnMut(JunctionLeader<'e>),
    ) {
        let t = self.type_of::<MIXED>(me);
        let row = self.row();
        let link = &row.links[l];
        let lane = link.from;
        // how far a turning vehicle sweeps past a crossing: the link's and the ego's alone
        let sagitta = if link.radius_m.is_finite() {
            let r = link.radius_m;
            let l2 = t.length_m + 2.0;
            r - (r * r - 0.25 * l2 * l2).sqrt()
        } else {
            0.0
        };
        for c in &self.foe_conflicts[l] {
            let foe_lane = c.foe_lane;
            let on_foe = &self.lanes[foe_lane];
            if on_foe.vehicles.is_empty()
                && on_foe.successors.iter().all(|&o| {
                    self.lanes[o]
                        .vehicles
                        .back()
                        .is_none_or(|x| x.pos_m >= self.length_of::<MIXED>(x, t))
                })
            {
                // nobody on the foe lane, nor overhanging it: the hindmost vehicle of each lane
                // after it is the first that could (the search below stops at the first that
                // does not)
                continue;
            }
            let foe_exit = c.foe_exit;
            let dist_to_crossing = dist - c.behind_for_ego_m;
            let foe_len = c.foe_len_m;
            let foe_dist_to_crossing = c.foe_dist_to_crossing_m;
            let (same_target, same_source, cont_lane) = (c.same_target, c.same_source, c.cont_lane);
            let (crossing_w, foe_crossing_w) = (c.crossing_w_m, c.foe_crossing_w_m);
            if dist_to_crossing + crossing_w < 0.0 && !same_target {
                continue;
            }
            let ignore_green_cont = c.cont_entries.is_some_and(|(a, b)| {
                let green = |x| matches!(self.link_state(x), b'G' | b'g');
                green(a) && green(b)
            });
            let on_lane = self.lanes[foe_lane]
                .vehicles
                .as_slice()
                .iter()
                .map(|x| (x, x.pos_m - self.length_of::<MIXED>(x, t), true));
            let beyond = self.lanes[foe_lane].successors.iter().flat_map(|&o| {
                self.lanes[o]
                    .vehicles
                    .as_slice()
                    .iter()
                    .rev()
                    .take_while(|x| x.pos_m < self.length_of::<MIXED>(x, t))
                    .filter(move |x| {
                        let p = &self.paths[x.path as usize];
                        x.idx > 0 && p.lanes[x.idx as usize - 1] == foe_lane
                    })
                    .map(move |x| (x, foe_len + x.pos_m - self.length_of::<MIXED>(x, t), false))
            });
            for (leader, leader_back, front_on_lane) in on_lane.chain(beyond) {
                if leader.name == me.name {
                    continue;
                }
                let leader_len = self.length_of::<MIXED>(leader, t);
                let leader_back_dist = foe_dist_to_crossing - leader_back;
                let past = leader_back_dist + foe_crossing_w + sagitta < 0.0;
                let entered = leader_back_dist < leader_len;
                let cannot_ignore = cont_lane || same_target || same_source;
                let in_the_way = ((!past && dist_to_crossing > 0.0)
                    || (same_target && dist_to_crossing > leader_back_dist - leader_len))
                    && entered
                    && (!c.dummy_merge || same_source)
                    && !c.foe_exit_at_internal_junction;
                // (the registered approach is looked up only where it decides)
                let will_pass = || {
                    self.approaches[foe_exit]
                        .iter()
                        .find(|a| a.vehicle == leader.name)
                        .map_or(same_target, |a| a.will_pass)
                };
                if !in_the_way && ignore_green_cont {
                    continue;
                }
                if dist_to_crossing < -POSITION_EPS && !in_the_way {
                    continue;
                }
                if same_source
                    && ego_lane == lane
                    && leader_back + leader_len < me.pos_m - t.length_m
                {
                    continue;
                }
                if (!cannot_ignore || same_target) && front_on_lane && !in_the_way && !will_pass() {
                    continue; // the foe will not pass
                }
                let gap_m = if cont_lane && !same_source {
                    f64::MIN
                } else {
                    if past && !same_target {
                        continue;
                    }
                    dist_to_crossing - t.min_gap_m - leader_back_dist - foe_crossing_w
                };
                let stop_asap = if front_on_lane {
                    cannot_ignore
                } else {
                    same_target || same_source
                };
                found(JunctionLeader {
                    veh: leader,
                    foe_lane,
                    gap_m,
                    dist_to_crossing_m: if stop_asap { -1.0 } else { dist_to_crossing },
                    in_the_way,
                });
            }
        }
    }

    /// The junction entry link of the turn whose internal lane is `lane`.
    fn cont_entry_of(&self, lane: usize) -> Option<LinkId> {
        self.row().entry_into[lane]
    }

    /// `MSVehicle::isLeader`: whether the foe leads the ego at link `l`.
    fn is_leader(&self, me: &Vehicle, ego_lane: usize, l: LinkId, ll: &JunctionLeader<'_>) -> bool {
        if !self.lanes[ego_lane].internal {
            return true;
        }
        let foe = ll.veh;
        let foe_lane_now = self.paths[foe.path as usize].lanes[foe.idx as usize];
        if !self.lanes[foe_lane_now].internal {
            return true;
        }
        let row = self.row();
        let is_internal = |x: usize| self.lanes[x].internal;
        let (ego_t, foe_t) = (self.entry_of(me), self.entry_of(foe));
        let link = &row.links[l];
        let (mut ego_et, mut foe_et) = (ego_t.conflict_ms, foe_t.entry_ms);
        if row.normal_before(is_internal, foe_lane_now) == row.normal_before(is_internal, link.from)
        {
            ego_et = ego_t.never_yield_ms;
            foe_et = foe_t.never_yield_ms;
        } else if let (Some(entry), Some(foe_entry)) = (
            self.cont_entry_of(link.from),
            self.cont_entry_of(foe_lane_now),
        ) {
            let (s, fs) = (self.link_state(entry), self.link_state(foe_entry));
            let red = |x: u8| x == b'r' || x == b'u';
            let prio = |x: u8| x.is_ascii_uppercase();
            let yellow = |x: u8| x == b'y' || x == b'Y';
            let gap = ll.gap_m;
            let (response, response2) = if red(s) || red(fs) {
                if !red(fs) && foe.speed_mps > HALTING_SPEED_MPS && gap < 0.0 {
                    let foe_gap = -gap - self.length_of_any(foe);
                    let ft = self.type_of_any(foe);
                    let foe_brake =
                        crate::krauss::brake_gap(foe.speed_mps, ft.decel_mps2, ft.tau_s);
                    if foe_gap < foe_brake {
                        (true, false)
                    } else {
                        (false, true)
                    }
                } else {
                    (red(fs), red(s))
                }
            } else if prio(s) != prio(fs) {
                (!prio(s), !prio(fs))
            } else if yellow(s) && yellow(fs) {
                (foe.speed_mps >= me.speed_mps, me.speed_mps >= foe.speed_mps)
            } else {
                self.response_bits(entry, foe_entry)
            };
            if !response {
                foe_et = foe_t.conflict_ms;
                ego_et = ego_t.entry_ms;
            } else if response2 {
                foe_et = foe_t.conflict_ms;
                ego_et = ego_t.conflict_ms;
            }
        }
        if ego_et == foe_et {
            if me.speed_mps == foe.speed_mps {
                self.names.get(me.name as usize) < self.names.get(foe.name as usize)
            } else {
                me.speed_mps < foe.speed_mps
            }
        } else {
            ego_et > foe_et
        }
    }

    /// The length of `veh`, whatever the run.
    fn length_of_any(&self, veh: &Vehicle) -> f64 {
        self.type_of_any(veh).length_m
    }

    /// Whether entry link `a` yields to `b` and `b` to `a`, by the junction's table.
    fn response_bits(&self, a: LinkId, b: LinkId) -> (bool, bool) {
        let row = self.row();
        (row.yields(a, b), row.yields(b, a))
    }
}
