//! Yielding (SUMO's `processLinkApproaches` and `MSLink::opened`): after every vehicle planned
//! and registered its approaches, each goes link by link along its plan and passes a link only
//! if it is open to it — a minor link only when no foe that will pass arrives while the vehicle
//! is on it (with a 1-s margin, `jmTimegapMinor`), and only from within its visibility
//! distance. The first link it may not pass sets its speed to the one that stops before it.

use crate::approach::{Approach, LinkItem, to_ms};
use crate::engine::Engine;
use crate::krauss::{EPS, HALTING_SPEED_MPS, MinMax2, VehicleType, brake_gap};
use crate::right_of_way::LinkId;
use crate::vehicle::Vehicle;

/// SUMO's `MSLink::myLookaheadTime` (`jmTimegapMinor` by default), ms.
const LOOKAHEAD_MS: i64 = 1000;
/// `--time-to-impatience`'s default: a vehicle waiting this long is fully impatient, ms.
const TIME_TO_IMPATIENCE_MS: f64 = 180_000.0;

/// Whether `veh` is on an internal lane.
fn veh_on_internal(e: &Engine, veh: &Vehicle) -> bool {
    let lane = e.paths[veh.path as usize].lanes[veh.idx as usize];
    e.lanes[lane].internal
}

/// `unsafeMergeSpeeds`: whether the follower could not stop as well as the leader.
fn unsafe_merge(
    leader_speed: f64,
    follower_speed: f64,
    leader_decel: f64,
    follower_decel: f64,
) -> bool {
    leader_speed * leader_speed / leader_decel <= follower_speed * follower_speed / follower_decel
}

impl Engine {
    /// Registers every vehicle's planned approaches at the links of its plan
    /// (`setApproachingForAllLinks`).
    #[inline(always)]
    pub(crate) fn register_approaches(&mut self) {
        let mut approaches = std::mem::take(&mut self.approaches);
        for a in &mut approaches {
            a.clear();
        }
        let items = self.link_items.borrow();
        let spans = self.item_spans.borrow();
        let row = self.row();
        for span in spans.iter() {
            let veh = &self.lanes[span.lane as usize].vehicles.as_slice()[span.idx as usize];
            let t = self.type_of_any(veh);
            let waiting_ms = (veh.waiting_s * 1000.0) as i64;
            for item in &items[span.start as usize..span.end as usize] {
                if !row.watched[item.link] {
                    continue; // nobody reads this link's approaches
                }
                let len = row.links[item.link].length_m;
                let leave_ms = item.arrival_ms
                    + to_ms(
                        (len + t.length_m)
                            / (0.5 * (item.arrival_speed + item.leave_speed())).max2(EPS),
                    );
                approaches[item.link].push(Approach {
                    vehicle: veh.name,
                    arrival_ms: item.arrival_ms,
                    leave_ms,
                    arrival_speed: item.arrival_speed,
                    leave_speed: item.leave_speed(),
                    will_pass: item.request,
                    arrival_speed_braking: item.arrival_speed_braking,
                    waiting_ms,
                    dist_m: item.dist_m,
                    speed_mps: veh.speed_mps,
                    decel_mps2: t.decel_mps2,
                });
            }
        }
        drop(items);
        drop(spans);
        self.approaches = approaches;
    }

    /// Lowers each vehicle's planned speed where a link of its plan is not open to it.
    #[inline(always)]
    pub(crate) fn yield_at_links(&self) {
        let items = self.link_items.borrow();
        let spans = self.item_spans.borrow();
        for span in spans.iter() {
            let veh = &self.lanes[span.lane as usize].vehicles.as_slice()[span.idx as usize];
            let v = self.pass_links(veh, &items[span.start as usize..span.end as usize]);
            veh.v_plan.set(v);
        }
    }

    /// The type of `veh`, whatever the run.
    pub(crate) fn type_of_any(&self, veh: &Vehicle) -> &VehicleType {
        if self.mixed {
            &self.types[veh.vt as usize].params
        } else {
            &self.vtype
        }
    }

    /// `processLinkApproaches`: the speed `veh` may drive this step along `plan`.
    #[inline(always)]
    fn pass_links(&self, veh: &Vehicle, plan: &[LinkItem]) -> f64 {
        let t = self.type_of_any(veh);
        let v = veh.speed_mps;
        // (read only at a link that may be closed to it)
        let impatience = || {
            let waiting_ms = (veh.waiting_s * 1000.0) as i64;
            (waiting_ms as f64 / TIME_TO_IMPATIENCE_MS).clamp(0.0, 1.0)
        };
        for item in plan {
            if !item.request {
                let from = self.row().links[item.link].from;
                if self.lanes[from].internal && veh_on_internal(self, veh) {
                    self.yield_junction_entry(veh);
                }
                return item.v_wait;
            }
            let l = item.link;
            let link = &self.row().links[l];
            let state = self.link_state(l);
            if matches!(state, b'G' | b'M' | b'O') {
                continue; // a priority link is open (and needs no sight of foes)
            }
            let yellow = state == b'y' || state == b'Y';
            let can_brake = item.dist_m > brake_gap(v, t.decel_mps2, 0.0) || v < t.decel_mps2;
            let beyond_stop_line = item.dist_m < 0.0;
            if yellow && can_brake && !beyond_stop_line {
                return item.v_wait;
            }
            let opened = yellow
                || self.opened(
                    l,
                    item,
                    t,
                    veh.name,
                    if can_brake { impatience() } else { 1.0 },
                    beyond_stop_line,
                );
            if opened
                && !state.is_ascii_uppercase()
                && !self.last_was_cont_major(l)
                && !link.cont
                && !beyond_stop_line
                && item.dist_m > link.visibility_m
                && (can_brake || !yellow)
            {
                return item.v_wait; // must first come within sight of its foes
            }
            if !opened {
                let unsignalised = link.tl_index.is_none();
                if !(can_brake
                    || !unsignalised
                    || item.dist_m >= brake_gap(v, t.emergency_decel_mps2, 0.0))
                {
                    continue; // cannot stop before an unsignalised link: passes
                }
                return item.v_wait;
            }
        }
        veh.v_plan.get()
    }

    /// `MSLink::opened` for the vehicle `ego` of type `t` with its item at link `l`.
    #[inline]
    fn opened(
        &self,
        l: LinkId,
        item: &LinkItem,
        t: &VehicleType,
        ego: u32,
        impatience: f64,
        ignore_red: bool,
    ) -> bool {
        let link = &self.row().links[l];
        let state = self.link_state(l);
        if (state == b'r' || state == b'u') && !ignore_red {
            return false;
        }
        if link.cont {
            return true;
        }
        let leave_ms = item.arrival_ms
            + to_ms(
                (link.length_m + t.length_m)
                    / (0.5 * (item.arrival_speed + item.leave_speed())).max2(EPS),
            );
        let entry_state = self.cont_entry(l).map(|e| self.link_state(e));
        if state.is_ascii_uppercase() || entry_state == Some(b'G') {
            return true;
        }
        let last_was_cont_red = entry_state == Some(b'r');
        link.foe_links.iter().all(|&f| {
            let same_target = self.row().links[f].target == link.target;
            !self.approaches[f].iter().any(|a| {
                a.vehicle != ego
                    && (!last_was_cont_red || a.speed_mps > HALTING_SPEED_MPS)
                    && self.blocked_by_foe(a, item, leave_ms, same_target, impatience, t)
            })
        })
    }

    /// `MSLink::blockedByFoe`: whether the approach `a` of a foe blocks the ego's item.
    #[inline]
    fn blocked_by_foe(
        &self,
        a: &Approach,
        item: &LinkItem,
        leave_ms: i64,
        same_target: bool,
        impatience: f64,
        t: &VehicleType,
    ) -> bool {
        if !a.will_pass {
            return false;
        }
        let arrival_ms = item.arrival_ms;
        let mut foe_arrival_ms = a.arrival_ms;
        let mut foe_speed_braking = a.arrival_speed_braking;
        if impatience > 0.0 && arrival_ms < a.arrival_ms {
            let fatb = self.foe_arrival_braking(arrival_ms, a, impatience, &mut foe_speed_braking);
            foe_arrival_ms =
                ((1.0 - impatience) * a.arrival_ms as f64 + impatience * fatb as f64) as i64;
        }
        if a.leave_ms < arrival_ms {
            // the ego would follow the foe
            same_target
                && (arrival_ms - a.leave_ms < LOOKAHEAD_MS
                    || unsafe_merge(
                        a.leave_speed,
                        item.arrival_speed,
                        a.decel_mps2,
                        t.decel_mps2,
                    ))
        } else if foe_arrival_ms > leave_ms + LOOKAHEAD_MS {
            // the ego would lead the foe
            same_target
                && unsafe_merge(
                    item.leave_speed(),
                    foe_speed_braking,
                    t.decel_mps2,
                    a.decel_mps2,
                )
        } else {
            true
        }
    }

    /// `computeFoeArrivalTimeBraking`: when the foe would arrive if it braked as much as the
    /// ego's impatience expects of it.
    fn foe_arrival_braking(
        &self,
        arrival_ms: i64,
        a: &Approach,
        impatience: f64,
        speed_braking: &mut f64,
    ) -> i64 {
        let now_ms = i64::from(self.time_s) * 1000;
        if arrival_ms - arrival_ms % 1000 == a.arrival_ms - a.arrival_ms % 1000 {
            return a.arrival_ms;
        }
        // the ego's actual arrival falls on a simulation step
        let arrival_ms = if arrival_ms % 1000 > 0 {
            arrival_ms - arrival_ms % 1000 + 1000
        } else {
            arrival_ms
        };
        let m = a.decel_mps2 * impatience;
        let dt = (a.arrival_ms - arrival_ms) as f64 / 1000.0;
        let d = dt * m;
        let area = dt * d / 2.0;
        let v = a.dist_m / ((a.arrival_ms - now_ms + 1000) as f64 / 1000.0);
        let dist2 = a.dist_m - v * ((arrival_ms - now_ms) as f64 / 1000.0);
        if 0.5 * v * v / m <= dist2 {
            *speed_braking = 0.0;
            return a.arrival_ms + 30_000;
        }
        let x = ((4.0 * (v - d) * (v - d) - 8.0 * m * area).sqrt() * -0.5 - d + v) / m;
        *speed_braking = v - (dt + x) * m;
        a.arrival_ms + to_ms(x)
    }
}
