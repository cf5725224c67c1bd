//! The look-ahead (SUMO's `planMove`): each vehicle's safe upper bound on its next speed, from
//! the previous step's state of the whole network (Jacobi), so the plan reads and never moves.

use crate::approach::{ItemSpan, LinkItem, LinkPlanner, speed_after};
use crate::engine::Engine;
use crate::krauss::{
    Bounds, EPS, Krauss, MinMax2, POSITION_EPS, SPEED_SNAP_MPS, VehicleType, brake_gap,
};
use crate::lane::LaneState;
use crate::vehicle::{Path, Vehicle};

/// Where a vehicle `seen` metres before the stop line aims to stop: 1 m before it, less when it
/// cannot brake that early, never closer than POSITION_EPS (`planMoveInternal`).
#[inline]
fn stop_line_dist(seen: f64, brake_dist: f64) -> f64 {
    let offset = if seen >= brake_dist {
        (seen - brake_dist).min2(1.0)
    } else {
        1.0
    };
    (seen - offset.max2(POSITION_EPS)).max2(0.0)
}

impl Engine {
    /// Plans every vehicle from the previous step's state (into [`Vehicle::v_plan`]);
    /// `YIELD` is [`Engine::yielding`].
    #[inline(always)]
    pub(crate) fn plan_all<const YIELD: bool>(&self) {
        if YIELD {
            self.link_items.borrow_mut().clear();
            self.item_spans.borrow_mut().clear();
        }
        if self.mixed {
            self.plan_lanes::<true, YIELD>();
        } else {
            self.plan_lanes::<false, YIELD>();
        }
    }

    /// [`Engine::plan_all`] with one vehicle type (`MIXED` false: the engine's own) or a type
    /// per vehicle; with `YIELD`, each vehicle also plans the links ahead (into
    /// [`Engine::link_items`]), for a net whose links yield.
    #[inline(always)]
    fn plan_lanes<const MIXED: bool, const YIELD: bool>(&self) {
        if YIELD {
            // each vehicle's items go straight to the end of the step's list
            let mut all = self.link_items.borrow_mut();
            let mut spans = self.item_spans.borrow_mut();
            for (lane, here) in self.lanes.iter().enumerate() {
                let mut leader = None;
                for (idx, me) in here.vehicles.as_slice().iter().enumerate() {
                    let start = all.len() as u32;
                    me.v_plan
                        .set(self.plan::<MIXED, true>(here, me, leader, &mut all));
                    let end = all.len() as u32;
                    if end > start {
                        spans.push(ItemSpan {
                            start,
                            end,
                            lane: lane as u32,
                            idx: idx as u32,
                        });
                    }
                    leader = Some(me);
                }
            }
        } else {
            let mut items = Vec::new();
            for here in &self.lanes {
                let mut leader = None;
                for me in here.vehicles.as_slice() {
                    me.v_plan
                        .set(self.plan::<MIXED, false>(here, me, leader, &mut items));
                    leader = Some(me);
                }
            }
        }
    }

    /// The vehicle type of `veh`.
    #[inline(always)]
    pub(crate) fn type_of<const MIXED: bool>(&self, veh: &Vehicle) -> &VehicleType {
        if MIXED {
            &self.types[veh.vt as usize].params
        } else {
            &self.vtype
        }
    }

    /// The plan's cheap bounds for the type of `veh`.
    #[inline(always)]
    fn bounds_of<const MIXED: bool>(&self, veh: &Vehicle) -> &Bounds {
        if MIXED {
            &self.types[veh.vt as usize].bounds
        } else {
            &self.bounds
        }
    }

    /// [`Engine::vehicle_limit`] with the type known at compile time.
    #[inline(always)]
    fn limit_of<const MIXED: bool>(&self, lane: usize, veh: &Vehicle) -> f64 {
        (self.lanes[lane].speed_mps * veh.speed_factor)
            .min2(self.type_of::<MIXED>(veh).max_speed_mps)
    }

    /// The length of `veh` (`t` is the ego's type, the only one without `MIXED`).
    #[inline(always)]
    pub(crate) fn length_of<const MIXED: bool>(&self, veh: &Vehicle, t: &VehicleType) -> f64 {
        if MIXED {
            self.types[veh.vt as usize].params.length_m
        } else {
            t.length_m
        }
    }

    /// Krauss `followSpeed` of an ego of type `t` behind `leader` at `gap`: the leader's
    /// apparent deceleration is its type's.
    #[inline(always)]
    pub(crate) fn follow<const MIXED: bool>(
        &self,
        t: &VehicleType,
        gap: f64,
        v: f64,
        leader: &Vehicle,
    ) -> f64 {
        if MIXED {
            let b_leader = self.types[leader.vt as usize].params.apparent_decel_mps2;
            t.safe_follow(gap, v, leader.speed_mps, b_leader)
                .min2(t.max_next_speed(v))
        } else {
            t.follow_speed(gap, v, leader.speed_mps)
        }
    }

    /// The safe upper bound on the next speed of `me` on the lane `here`, behind `leader` on the
    /// same lane (`None` for the lane's front vehicle).
    #[inline(always)]
    fn plan<const MIXED: bool, const YIELD: bool>(
        &self,
        here: &LaneState,
        me: &Vehicle,
        leader: Option<&Vehicle>,
        items: &mut Vec<LinkItem>,
    ) -> f64 {
        let t = self.type_of::<MIXED>(me);
        let v = me.speed_mps;
        if let Some(leader) = leader
            && v == 0.0
            && !(YIELD && here.internal)
        {
            let gap = leader.pos_m - self.length_of::<MIXED>(leader, t) - me.pos_m - t.min_gap_m;
            if leader.speed_mps == 0.0 && gap < EPS + SPEED_SNAP_MPS {
                // standing closed up behind a standing leader: v_stop(gap) < the snap speed, and
                // every other bound can only be lower, so the vehicle stays put (the most common
                // vehicle-step of a congested day, hence tested before anything else)
                return 0.0;
            }
        }
        let max_v = t.max_next_speed(v);
        let v_min_comfort = (v - t.decel_mps2).max2(0.0);
        let b = t.decel_mps2;
        let bounds = self.bounds_of::<MIXED>(me);
        // whether `leader` at `gap` can lower the bound `bound`: a cheap test that skips the
        // square root and divisions of the exact rule when it cannot (with a type per vehicle,
        // the leader's brake gap is bounded with the larger of the two decelerations)
        let binds = |gap: f64, leader: &Vehicle, bound: f64| {
            let lower = if MIXED {
                let h = self.types[leader.vt as usize].half_inv_apparent;
                bounds.brake_gap_lower_behind(leader.speed_mps, h)
            } else {
                bounds.brake_gap_lower(leader.speed_mps)
            };
            (gap < 0.0) | (gap + lower < bounds.stop_gap(bound))
        };
        let lane_max_v = me.limit_mps.max2(v_min_comfort);
        let mut v_pos = max_v.min2(lane_max_v);

        let mut seen = here.length_m - me.pos_m;
        // `vLinkPass`, the speed the vehicle could reach at the next link (with links planned)
        let mut v_link_pass = if YIELD {
            speed_after(t, seen, v_pos, t.accel_mps2).min2(lane_max_v)
        } else {
            0.0
        };
        // the speed below which a leader must not be able to bind for its test to be skipped:
        // with links planned, also the speed at the next link (and the last link's leave speed,
        // 0 while none is planned)
        macro_rules! bound_before_links {
            () => {
                if YIELD {
                    v_pos.max2(v_link_pass).max2(0.0)
                } else {
                    v_pos
                }
            };
        }
        // a leader's safe speed bounds the running bound and the speed at the next link
        macro_rules! adapt_before_links {
            ($vsafe:expr) => {{
                let vs = $vsafe;
                v_pos = v_pos.min2(vs);
                if YIELD {
                    v_link_pass = v_link_pass.min2(vs);
                }
            }};
        }
        if let Some(leader) = leader {
            let gap = leader.pos_m - self.length_of::<MIXED>(leader, t) - me.pos_m - t.min_gap_m;
            if binds(gap, leader, bound_before_links!()) {
                adapt_before_links!(self.follow::<MIXED>(t, gap, v, leader));
            }
        } else {
            // vehicles that have left this lane but still overhang it (partial occupation)
            for &s in &here.successors {
                if let Some(leader) = self.lanes[s].vehicles.back() {
                    let leader_len = self.length_of::<MIXED>(leader, t);
                    if leader.pos_m < leader_len {
                        let gap = seen + leader.pos_m - leader_len - t.min_gap_m;
                        if binds(gap, leader, bound_before_links!()) {
                            adapt_before_links!(self.follow::<MIXED>(t, gap, v, leader));
                        }
                    }
                }
                if MIXED {
                    // a vehicle longer than the short lane after this one (a bus past a
                    // right-turn lane) can overhang this lane from two lanes ahead
                    let s_len = self.lanes[s].length_m;
                    for &s2 in &self.lanes[s].successors {
                        if let Some(leader) = self.lanes[s2].vehicles.back() {
                            let leader_len = self.length_of::<MIXED>(leader, t);
                            if leader.pos_m - leader_len < -s_len {
                                let gap = seen + s_len + leader.pos_m - leader_len - t.min_gap_m;
                                adapt_before_links!(self.follow::<MIXED>(t, gap, v, leader));
                            }
                        }
                    }
                }
            }
        }

        if here.successors.is_empty() {
            return v_pos; // a lane that leads nowhere is the last of every route on it
        }
        // beyond `far` nothing can bind below max_v (see the krauss tests); a leader's back
        // can reach back across lane ends by its length, so with longer vehicles than the
        // study's cars the look-ahead reaches that much farther
        let far = max_v
            + bounds.brake_gap_upper(max_v)
            + 1.0
            + if MIXED { self.max_length_m } else { 0.0 };
        if !YIELD && seen >= far && here.siblings.is_empty() {
            return v_pos; // far from the lane's end (most vehicles on an approach)
        }
        let path = &self.paths[me.path as usize];
        if YIELD && !here.internal && v_pos <= crate::krauss::SPEED_SNAP_MPS {
            // standing (in a queue): it asks to pass no link, so its approaches are never
            // read, and it stops at the first link (SUMO's wait speed there is as low)
            return v_pos;
        }
        let first_item = items.len();
        // the running quantities of SUMO's look-ahead that only the link items need (built
        // only for a vehicle that may plan links)
        let mut p = LinkPlanner {
            t,
            v,
            now_ms: i64::from(self.time_s) * 1000,
            v_link_pass,
            look_ahead_m: 0.0,
            brake_dist_m: 0.0,
            on_internal: here.internal,
            slowed_for_minor: false,
            had_non_internal: false,
            seen_internal_m: 0.0,
            seen_non_internal_m: 0.0,
            items,
            first_item,
        };
        if YIELD {
            if p.on_internal {
                p.seen_internal_m = seen;
            }
            p.look_ahead_m = max_v + crate::krauss::brake_gap(max_v, t.decel_mps2, t.tau_s);
            p.brake_dist_m = brake_gap(v, t.decel_mps2, 0.0);
        }
        // the speed below which a leader must not be able to bind for its test to be skipped:
        // with links planned, also the speed at the next link and the last link's leave speed
        macro_rules! bound {
            () => {
                if YIELD {
                    v_pos
                        .max2(p.v_link_pass)
                        .max2(p.last().map_or(0.0, |l| l.leave_speed()))
                } else {
                    v_pos
                }
            };
        }
        // a leader's safe speed bounds the running bound and the speed at the next link; the
        // link before its lane expects to be left no faster than it allows
        macro_rules! adapt_to_leader {
            ($vsafe:expr, $gap:expr, $leader:expr) => {{
                let vs = $vsafe;
                v_pos = v_pos.min2(vs);
                if YIELD {
                    p.v_link_pass = p.v_link_pass.min2(vs);
                    if let Some(last) = p.last_mut() {
                        let accel_v = last.leave_speed();
                        last.adapt_leave_speed(self.follow::<MIXED>(t, $gap, accel_v, $leader));
                    }
                }
            }};
        }
        if YIELD
            && !here.internal
            && here.siblings.is_empty()
            && me.idx as usize + 1 < path.lanes.len()
        {
            // far from the junction only the first link is ever read (by the foes that yield
            // to it), and nothing beyond it can bind: neither the bound nor the speed the
            // link expects to be left with, which is at most the next lane's limit
            let i = me.idx as usize;
            let next_limit = self.limit_of::<MIXED>(path.lanes[i + 1], me);
            let cap = max_v.max2(next_limit);
            let far_yield = cap + bounds.brake_gap_upper(cap) + 1.0 + self.yield_margin_m;
            if seen >= far_yield {
                self.plan_link::<MIXED>(
                    &mut p,
                    me,
                    path.lanes[i],
                    path.links[i],
                    seen,
                    &mut v_pos,
                    lane_max_v,
                    next_limit,
                );
                return v_pos;
            }
        }
        let here_lane = path.lanes[me.idx as usize];
        if !here.siblings.is_empty() {
            v_pos = self.adapt_to_siblings::<MIXED>(me, path, me.idx as usize, seen, v_pos, None);
        }
        let mut i = me.idx as usize;
        if i + 1 == path.lanes.len() {
            if path.dead_end {
                // the route goes on only from another lane: stop at this one's end
                v_pos = v_pos.min2(t.stop_speed(seen, v));
            }
            return v_pos; // on the last lane: nothing lies ahead but the route's end
        }
        // distance to the stop line when the signal link ahead was passed open (for the floor below)
        let mut entry_seen = None;
        // nothing beyond `far` can bind (see the krauss tests), so the look-ahead stops there
        while i + 1 < path.lanes.len() && (YIELD || seen < far) {
            let mut look_ahead_ends = false;
            if YIELD {
                let (lane, next) = (path.lanes[i], path.lanes[i + 1]);
                let l = path.links[i];
                let lane_limit = if i == me.idx as usize {
                    lane_max_v
                } else {
                    self.limit_of::<MIXED>(lane, me)
                };
                let next_limit = self.limit_of::<MIXED>(next, me);
                look_ahead_ends = self.plan_link::<MIXED>(
                    &mut p, me, here_lane, l, seen, &mut v_pos, lane_limit, next_limit,
                );
            }
            if let Some((at, link)) = path.signal
                && at == i
            {
                let brake_dist = if YIELD {
                    p.brake_dist_m
                } else {
                    brake_gap(v, b, 0.0)
                };
                let must_stop = match self.signal[link] {
                    b'r' => true,
                    b'y' => seen >= brake_dist,
                    _ => false,
                };
                if must_stop {
                    let stop_dist = stop_line_dist(seen, brake_dist);
                    if stop_dist < bounds.stop_gap_1s(v_pos) {
                        v_pos = v_pos.min2(t.stop_speed(stop_dist, v));
                    }
                    break;
                }
                entry_seen = Some((seen, brake_dist));
            }
            if look_ahead_ends {
                break;
            }
            i += 1;
            let next = path.lanes[i];
            let limit = (self.lanes[next].speed_mps * me.speed_factor).min2(t.max_speed_mps);
            if limit < v_pos {
                // SUMO 1.28 floors this at v − b − NUMERICAL_EPS ("speed limits are not emergencies")
                v_pos = v_pos.min2(t.free_speed(seen, limit).max2(v_min_comfort - EPS));
            }
            let nl = &self.lanes[next];
            if YIELD {
                p.v_link_pass = speed_after(t, nl.length_m, v_pos, t.accel_mps2).min2(limit);
            }
            if let Some(leader) = nl.vehicles.back() {
                let gap = seen + leader.pos_m - self.length_of::<MIXED>(leader, t) - t.min_gap_m;
                if binds(gap, leader, bound!()) {
                    adapt_to_leader!(self.follow::<MIXED>(t, gap, v, leader), gap, leader);
                }
            }
            if YIELD {
                if let Some(last) = p.last_mut() {
                    last.v_wait = last.v_wait.min2(v_pos);
                }
                if nl.internal {
                    p.seen_internal_m += nl.length_m;
                } else {
                    p.seen_non_internal_m += nl.length_m;
                }
            }
            seen += nl.length_m;
            if !nl.siblings.is_empty() {
                v_pos = self.adapt_to_siblings::<MIXED>(me, path, i, seen, v_pos, entry_seen);
            }
        }
        v_pos
    }

    /// Vehicles on a sibling internal lane that have not yet diverged from the ego's internal lane
    /// `path.lanes[i]` are leaders (SUMO's same-source link leaders, `MSLink::getLeaderInfo`).
    /// `seen` is the distance from the ego's front to the end of that lane; `entry_seen` the
    /// distance to the stop line and the brake distance when the ego is still before it.
    fn adapt_to_siblings<const MIXED: bool>(
        &self,
        me: &Vehicle,
        path: &Path,
        i: usize,
        seen: f64,
        mut v_pos: f64,
        entry_seen: Option<(f64, f64)>,
    ) -> f64 {
        let t = self.type_of::<MIXED>(me);
        let v = me.speed_mps;
        let own = path.lanes[i];
        let own_len = self.lanes[own].length_m;
        let on_own = i == me.idx as usize;
        let bound = v_pos;
        for sib in &self.lanes[own].siblings {
            let to_divergence = seen - sib.behind_divergence_m;
            if to_divergence < 0.0 {
                continue; // the ego has passed the point where the lanes separate
            }
            let s_len = self.lanes[sib.lane].length_m;
            // foes with their front on the sibling lane, and foes on its successor whose back is
            // still on it; `back` is measured on the sibling lane
            let on_sibling = self.lanes[sib.lane]
                .vehicles
                .as_slice()
                .iter()
                .map(|x| (x, x.pos_m - self.length_of::<MIXED>(x, t), true));
            let beyond = self.lanes[sib.lane].successors.iter().flat_map(|&o| {
                self.lanes[o]
                    .vehicles
                    .as_slice()
                    .iter()
                    .rev()
                    .take_while(|x| x.pos_m < self.length_of::<MIXED>(x, t))
                    .filter(move |x| {
                        let p = &self.paths[x.path as usize];
                        x.idx > 0 && p.lanes[x.idx as usize - 1] == sib.lane
                    })
            });
            let beyond =
                beyond.map(|x| (x, s_len + x.pos_m - self.length_of::<MIXED>(x, t), false));
            for (foe, back, foe_on_junction) in on_sibling.chain(beyond) {
                let behind_divergence = sib.foe_diverged_at_m - back;
                if behind_divergence < 0.0 {
                    continue; // the foe's back has left the shared part
                }
                let foe_len = self.length_of::<MIXED>(foe, t);
                if on_own {
                    if back + foe_len < me.pos_m - t.length_m {
                        continue; // the foe is behind the ego
                    }
                    let in_the_way = to_divergence > 0.0 && behind_divergence < foe_len;
                    let leads = !foe_on_junction
                        || match me.entered_junction_s.cmp(&foe.entered_junction_s) {
                            std::cmp::Ordering::Greater => true,
                            std::cmp::Ordering::Less => false,
                            std::cmp::Ordering::Equal if me.speed_mps != foe.speed_mps => {
                                me.speed_mps < foe.speed_mps
                            }
                            std::cmp::Ordering::Equal => me.name < foe.name,
                        };
                    if !(leads || in_the_way) {
                        continue;
                    }
                }
                let gap = to_divergence - t.min_gap_m - behind_divergence;
                let safe = if gap >= 0.0 {
                    self.follow::<MIXED>(t, gap, v, foe)
                } else {
                    t.stop_speed(seen - own_len - POSITION_EPS, v)
                };
                v_pos = v_pos.min2(safe);
            }
        }
        // before the stop line, a leader beyond it never forces harder braking than stopping at
        // the line would (SUMO raises the speed to the entry link's wait speed)
        if v_pos < bound
            && let Some((entry, brake_dist)) = entry_seen
        {
            let wait = t
                .stop_speed(stop_line_dist(entry, brake_dist), v)
                .min2(bound);
            v_pos = v_pos.max2(wait);
        }
        v_pos
    }
}
