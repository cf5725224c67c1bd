//! Safe gaps for a change (`MSLaneChanger::checkChange`, `MSCFModel::getSecureGap`) and the
//! follow speeds the lane-change pass uses (without the emergency relaxation, as SUMO's
//! `gComputeLC`).

use super::*;
use crate::engine::Engine;
use crate::krauss::{VehicleType, brake_gap};
use crate::vehicle::Vehicle;

impl Engine {
    /// `MSLaneChanger::checkChange`'s gaps: the blocked bits for a change in `dir` with the
    /// target lane's leader (placed already in this pass) and follower (not yet processed).
    pub(super) fn blocked_bits(
        &self,
        lc: &LaneChanging,
        veh: &Vehicle,
        t: &VehicleType,
        dir: i32,
        lead: Option<(&Vehicle, f64)>,
        follow: Option<(&Vehicle, f64)>,
    ) -> u32 {
        let (by_leader, by_follower) = if dir < 0 {
            (BLOCKED_BY_RIGHT_LEADER, BLOCKED_BY_RIGHT_FOLLOWER)
        } else {
            (BLOCKED_BY_LEFT_LEADER, BLOCKED_BY_LEFT_FOLLOWER)
        };
        let mut blocked = 0;
        if let Some((_, gap)) = follow
            && gap < 0.0
        {
            blocked |= by_follower | OVERLAPPING;
        }
        if let Some((_, gap)) = lead
            && gap < 0.0
        {
            blocked |= by_leader | OVERLAPPING;
        }
        if blocked & by_follower == 0
            && let Some((f, gap)) = follow
        {
            let ft = self.type_of_any(f);
            let accel = lc.accel(f.name, f.speed_mps);
            if gap < secure_gap_lc(ft, f.speed_mps, veh.speed_mps, t.decel_mps2, accel) {
                blocked |= by_follower;
            }
        }
        if blocked & by_leader == 0
            && let Some((l, gap)) = lead
        {
            let lt = self.type_of_any(l);
            let accel = lc.accel(veh.name, veh.speed_mps);
            if gap < secure_gap_lc(t, veh.speed_mps, l.speed_mps, lt.decel_mps2, accel) {
                blocked |= by_leader;
            }
        }
        blocked
    }
}

/// `maximumSafeFollowSpeed` during the lane-change pass: the speed that stops behind a
/// leader at `leader_mps`, `gap_m` ahead, that brakes with `leader_decel_mps2`.
pub(super) fn safe_follow_speed(
    t: &crate::krauss::VehicleType,
    gap_m: f64,
    leader_mps: f64,
    leader_decel_mps2: f64,
) -> f64 {
    let b = t.decel_mps2.max(leader_decel_mps2);
    crate::krauss::v_stop(gap_m + brake_gap(leader_mps, b, 0.0), t.decel_mps2, t.tau_s)
}

/// Krauss's `followSpeed`: the safe follow speed within the next step's acceleration.
pub(super) fn follow_speed(
    t: &crate::krauss::VehicleType,
    v: f64,
    gap_m: f64,
    leader_mps: f64,
    leader_decel_mps2: f64,
) -> f64 {
    safe_follow_speed(t, gap_m, leader_mps, leader_decel_mps2)
        .min((v + t.accel_mps2).min(t.max_speed_mps))
}

/// `MSCFModel::getSecureGap` during the lane-change pass: a follower that is braking (its last
/// acceleration `accel_mps2` below zero) needs only the gap its present braking leaves.
pub(super) fn secure_gap_lc(
    t: &VehicleType,
    speed_mps: f64,
    leader_mps: f64,
    leader_decel_mps2: f64,
    accel_mps2: f64,
) -> f64 {
    let gap = secure_gap(t, speed_mps, leader_mps, leader_decel_mps2);
    if accel_mps2 < -crate::krauss::EPS {
        let max_decel = t.decel_mps2.max(leader_decel_mps2);
        let leader_brake = brake_gap(leader_mps, max_decel, 0.0);
        let braking =
            (brake_gap(speed_mps, (-accel_mps2).min(t.decel_mps2), 0.0) - leader_brake).max(0.0);
        return gap.min(braking);
    }
    gap
}

/// `MSCFModel::getSecureGap` of a follower of type `t` at `speed_mps` behind a leader at
/// `leader_mps` that can brake with `leader_decel_mps2`.
pub(super) fn secure_gap(
    t: &crate::krauss::VehicleType,
    speed_mps: f64,
    leader_mps: f64,
    leader_decel_mps2: f64,
) -> f64 {
    let max_decel = t.decel_mps2.max(leader_decel_mps2);
    let leader_brake = brake_gap(leader_mps, max_decel, 0.0);
    (brake_gap(speed_mps, t.decel_mps2, t.tau_s) - leader_brake).max(0.0)
}
