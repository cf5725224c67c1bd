//! The links ahead in a vehicle's plan (SUMO's `DriveProcessItem`s, built in `planMoveInternal`)
//! and the approaches vehicles register at them (`MSLink::setApproaching`): when a vehicle
//! expects to arrive at each link and leave it, at what speeds, and whether it asks to pass.
//! Only runs with links that yield (`Engine::yielding`); the study's junction never does.

use crate::engine::Engine;
use crate::krauss::{
    EPS, Krauss, MinMax2, POSITION_EPS, SPEED_SNAP_MPS, VehicleType, brake_gap, emergency_decel,
    v_stop,
};
use crate::right_of_way::LinkId;

/// SUMO's `TIME2STEPS`: seconds to whole milliseconds, rounded half away from zero.
pub(crate) fn to_ms(s: f64) -> i64 {
    (s * 1000.0 + if s >= 0.0 { 0.5 } else { -0.5 }) as i64
}

/// `estimateSpeedAfterDistance`: the speed after `dist` from `v` at constant `accel`.
pub(crate) fn speed_after(t: &VehicleType, dist: f64, v: f64, accel: f64) -> f64 {
    t.max_speed_mps
        .min2((2.0 * dist * accel + v * v).max2(0.0).sqrt())
}

/// `getMinimalArrivalTime`: the least time to cover `dist` from `v0` arriving at `va`, ms.
pub(crate) fn min_arrival_ms(t: &VehicleType, dist: f64, v0: f64, va: f64) -> i64 {
    if dist <= 0.0 {
        return 0;
    }
    let va = va.max2(0.0);
    let accel = if va >= v0 {
        t.accel_mps2
    } else {
        -t.decel_mps2
    };
    let accel_time = if accel == 0.0 { 0.0 } else { (va - v0) / accel };
    let accel_way = accel_time * (va + v0) * 0.5;
    if dist >= accel_way {
        let cruise = v0.max2(va).max2(0.1);
        return to_ms(accel_time + (dist - accel_way) / cruise);
    }
    to_ms(-(v0 - (v0 * v0 + 2.0 * accel * dist).sqrt()) / accel)
}

/// `getMinimalArrivalSpeedEuler`: the lowest speed at which `dist` can be reached from `v`.
pub(crate) fn min_arrival_speed(t: &VehicleType, dist: f64, v: f64) -> f64 {
    let b = t.decel_mps2;
    if dist < v {
        299_792_459.0 // SUMO's INVALID_SPEED: no time left to brake
    } else if 2.0 * (dist - v * t.tau_s) * -b + v * v >= 0.0 {
        speed_after(t, dist - v * t.tau_s, v, -b)
    } else {
        b
    }
}

/// One link ahead in a vehicle's plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LinkItem {
    pub(crate) link: LinkId,
    /// The planned speed if the link is passed (the running bound when it was reached).
    pub(crate) v_pass: f64,
    /// The speed that stops before the link.
    pub(crate) v_wait: f64,
    /// Whether the vehicle asks to pass the link.
    pub(crate) request: bool,
    pub(crate) arrival_ms: i64,
    pub(crate) arrival_speed: f64,
    pub(crate) arrival_speed_braking: f64,
    /// Distance from the vehicle's front to the link, m.
    pub(crate) dist_m: f64,
    /// The speed it expects to leave the link with (negative: `v_pass`).
    pub(crate) leave_speed: f64,
}

impl LinkItem {
    /// `adaptLeaveSpeed`.
    pub(crate) fn adapt_leave_speed(&mut self, v: f64) {
        self.leave_speed = if self.leave_speed < 0.0 {
            v
        } else {
            self.leave_speed.min2(v)
        };
    }
    /// `getLeaveSpeed`.
    pub(crate) fn leave_speed(&self) -> f64 {
        if self.leave_speed < 0.0 {
            self.v_pass
        } else {
            self.leave_speed
        }
    }
}

/// The link items of one vehicle that planned any: `start..end` of the step's list, and
/// where the vehicle is (its lane, its place in the lane's queue).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct ItemSpan {
    pub(crate) start: u32,
    pub(crate) end: u32,
    pub(crate) lane: u32,
    pub(crate) idx: u32,
}

/// A vehicle's approach as registered at a link.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Approach {
    pub(crate) vehicle: u32,
    pub(crate) arrival_ms: i64,
    pub(crate) leave_ms: i64,
    pub(crate) arrival_speed: f64,
    pub(crate) leave_speed: f64,
    pub(crate) will_pass: bool,
    pub(crate) arrival_speed_braking: f64,
    pub(crate) waiting_ms: i64,
    pub(crate) dist_m: f64,
    pub(crate) speed_mps: f64,
    /// The approaching vehicle's comfortable deceleration, m/s².
    pub(crate) decel_mps2: f64,
}

/// The running quantities of a look-ahead that builds link items.
pub(crate) struct LinkPlanner<'a> {
    pub(crate) t: &'a VehicleType,
    /// The vehicle's speed now.
    pub(crate) v: f64,
    pub(crate) now_ms: i64,
    /// `vLinkPass`: the speed the vehicle could reach at the next link.
    pub(crate) v_link_pass: f64,
    /// SUMO's look-ahead distance: a step at the top speed and the braking distance from it.
    pub(crate) look_ahead_m: f64,
    /// The distance the vehicle needs to stop braking comfortably from its speed now, m.
    pub(crate) brake_dist_m: f64,
    /// Whether the vehicle is on an internal lane.
    pub(crate) on_internal: bool,
    pub(crate) slowed_for_minor: bool,
    pub(crate) had_non_internal: bool,
    pub(crate) seen_internal_m: f64,
    pub(crate) seen_non_internal_m: f64,
    /// The step's items of every vehicle planned so far; this vehicle's start at `first_item`.
    pub(crate) items: &'a mut Vec<LinkItem>,
    pub(crate) first_item: usize,
}

impl LinkPlanner<'_> {
    /// The last link this vehicle planned.
    #[inline(always)]
    pub(crate) fn last(&self) -> Option<&LinkItem> {
        self.items[self.first_item..].last()
    }
    /// The last link this vehicle planned, to adapt.
    #[inline(always)]
    pub(crate) fn last_mut(&mut self) -> Option<&mut LinkItem> {
        self.items[self.first_item..].last_mut()
    }
    /// Whether this vehicle has planned no link yet.
    #[inline(always)]
    pub(crate) fn none_planned(&self) -> bool {
        self.items.len() == self.first_item
    }
}

impl Engine {
    /// The state of link `l` now: its signal's, or its own.
    pub(crate) fn link_state(&self, l: LinkId) -> u8 {
        let link = &self.row().links[l];
        link.tl_index.map_or(link.state, |k| self.signal[k])
    }

    /// For a link out of the first part of a split turn (the link at its internal junction):
    /// the turn's entry link into the junction.
    pub(crate) fn cont_entry(&self, l: LinkId) -> Option<LinkId> {
        self.row().entry_of_turn[l]
    }

    /// `lastWasContMajor`: at an internal junction, whether the turn's entry link shows a
    /// priority green or a yellow.
    pub(crate) fn last_was_cont_major(&self, l: LinkId) -> bool {
        self.cont_entry(l).is_some_and(|e| {
            let s = self.link_state(e);
            s.is_ascii_uppercase() || s == b'y'
        })
    }

    /// Plans the link `l` at the end of the look-ahead's current lane, `seen` ahead and reached
    /// at the running bound `v_pos` (SUMO's `planMoveInternal`, one link): pushes its item
    /// and says whether the look-ahead ends there (a red or yellow the vehicle can stop for,
    /// or SUMO's end of the look-ahead). `lane_limit` and `next_limit` are the vehicle's speed
    /// limits on the current lane and on the lane after the link.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(crate) fn plan_link<const MIXED: bool>(
        &self,
        p: &mut LinkPlanner<'_>,
        me: &crate::vehicle::Vehicle,
        ego_lane: usize,
        l: LinkId,
        seen: f64,
        v_pos: &mut f64,
        lane_limit: f64,
        next_limit: f64,
    ) -> bool {
        let link = &self.row().links[l];
        let t = p.t;
        let state = self.link_state(l);
        let yellow_or_red = matches!(state, b'r' | b'y' | b'u' | b'Y');
        let stop_decel = if yellow_or_red {
            3.0f64.min2(t.emergency_decel_mps2).max2(t.decel_mps2)
        } else {
            t.decel_mps2
        };
        let brake_dist = if yellow_or_red {
            brake_gap(p.v, stop_decel, 0.0)
        } else {
            p.brake_dist_m
        };
        let major = state.is_ascii_uppercase();
        let vis = link.visibility_m;
        let mut offset = if yellow_or_red {
            1.0
        } else if major {
            (vis - POSITION_EPS).min2(1.0)
        } else {
            (vis - POSITION_EPS).min2(0.0)
        };
        if seen >= brake_dist {
            offset = offset.min2(seen - brake_dist);
        }
        let stop_dist = (seen - offset.max2(POSITION_EPS)).max2(0.0);
        let leaving = p.on_internal && p.none_planned();
        let abort = p.slowed_for_minor && !self.lanes[link.from].internal;
        let mut request = (*v_pos > SPEED_SNAP_MPS && !abort) || leaving;
        let mut v_wait = v_pos.min2(stop_speed_with(t, stop_dist, p.v, stop_decel));
        if self.lanes[link.from].internal {
            self.adapt_to_junction_leaders::<MIXED>(
                p,
                me,
                ego_lane,
                l,
                seen,
                v_pos,
                &mut v_wait,
                &mut request,
            );
        }
        let v_pos = *v_pos;
        if let Some(last) = p.last_mut() {
            last.adapt_leave_speed(lane_limit);
        }
        if yellow_or_red && seen >= brake_dist {
            let arrival_ms = p.now_ms - 1000 + min_arrival_ms(t, seen, v_pos, p.v_link_pass);
            p.items.push(LinkItem {
                link: l,
                v_pass: v_pos,
                v_wait,
                request: false,
                arrival_ms,
                arrival_speed: v_wait,
                arrival_speed_braking: 0.0,
                dist_m: seen,
                leave_speed: -1.0,
            });
            return true;
        }
        let mut arrival_speed = p.v_link_pass;
        let could_brake_for_minor = !major && brake_dist < seen && !self.last_was_cont_major(l);
        if could_brake_for_minor && seen > vis {
            let v_at_vis = v_stop(vis, t.decel_mps2, 0.0);
            arrival_speed = arrival_speed.min2(speed_after(t, vis, v_at_vis, t.accel_mps2));
            p.slowed_for_minor = true;
        }
        // when and how fast it arrives and leaves: read only at links whose approaches others
        // watch, and at the vehicle's own links that may be closed to it
        let (arrival_ms, arrival_speed_braking, leave_speed) =
            if self.row().watched[l] || !major || link.cont {
                let arrival_ms = p.now_ms - 1000 + min_arrival_ms(t, seen, v_pos, arrival_speed);
                let braking = if seen < brake_gap(v_pos, t.decel_mps2, t.tau_s) {
                    min_arrival_speed(t, seen, v_pos).min2(arrival_speed)
                } else {
                    0.0
                };
                let leave =
                    next_limit.min2(speed_after(t, link.length_m, arrival_speed, t.accel_mps2));
                (arrival_ms, braking, leave)
            } else {
                (0, 0.0, next_limit)
            };
        p.items.push(LinkItem {
            link: l,
            v_pass: v_pos,
            v_wait,
            request,
            arrival_ms,
            arrival_speed,
            arrival_speed_braking,
            dist_m: seen,
            leave_speed,
        });
        if !self.lanes[link.next].internal {
            p.had_non_internal = true;
        }
        (!request || v_pos <= 0.0 || seen > p.look_ahead_m)
            && p.had_non_internal
            && p.seen_non_internal_m > (t.length_m * 5.0).max2(t.length_m + p.seen_internal_m)
    }
}

/// Krauss `stopSpeed` with an explicit deceleration (the yellow's, when higher): the type's
/// `stop_speed` with `decel` for its own, without copying the type.
#[inline(always)]
pub(crate) fn stop_speed_with(t: &VehicleType, gap: f64, v: f64, decel: f64) -> f64 {
    let b = decel;
    let mut x = v_stop(gap, b, 1.0);
    if v - x > b + EPS {
        let e = (1.2 * emergency_decel(gap, v, 0.0, 1.0))
            .max2(b)
            .min2(v - x);
        x = (v - e).max2(0.0);
    }
    x.min2(t.max_next_speed(v))
}
