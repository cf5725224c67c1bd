//! What a blocked urgent change asks of its neighbours (LC2013's `informLeader` and
//! `informFollower`); the advices act in the next move through `_patchSpeed`.

use super::*;
use crate::engine::Engine;
use crate::krauss::{Krauss, VehicleType, brake_gap};
use crate::vehicle::Vehicle;

impl Engine {
    /// LC2013's `informLeader`: the speed the blocked changer plans, the advices to itself and
    /// to the target lane's leader; −1 when it means to overtake the leader.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn inform_leader(
        &self,
        lc: &mut LaneChanging,
        veh: &Vehicle,
        t: &VehicleType,
        blocked: u32,
        m_dir: u32,
        lead: Option<(&Vehicle, f64)>,
        remaining_s: f64,
        left_space_m: f64,
    ) -> f64 {
        let v = veh.speed_mps;
        let mut planned = v.min(t.stop_speed(left_space_m, v));
        for &(a, _) in &lc.state[veh.name as usize].advices {
            if a - v >= -t.decel_mps2 {
                planned = planned.min(a);
            }
        }
        let Some((nv, gap)) = lead else {
            return planned;
        };
        let nt = self.type_of_any(nv);
        let nv_accel = lc.accel(nv.name, nv.speed_mps);
        let neigh_next = nv.speed_mps - (-nv_accel).max(1.0);
        let neigh_next_gap = gap + (neigh_next - planned);
        let min_next = (v - t.decel_mps2).max(0.0);
        if blocked & (BLOCKED_BY_LEFT_LEADER | BLOCKED_BY_RIGHT_LEADER) != 0 {
            let overtake_m = (gap
                + nt.length_m
                + nt.min_gap_m
                + t.length_m
                + secure_gap_lc(nt, nv.speed_mps, v, t.decel_mps2, nv_accel))
            .max(0.0);
            let dv = planned - nv.speed_mps;
            let overtake_s = if dv > 0.0 {
                overtake_m / dv
            } else if nv.waiting_s > BLOCKER_IS_BLOCKED_S
                && t.length_m + t.min_gap_m + nt.length_m + nt.min_gap_m <= left_space_m
            {
                remaining_s - 1.0
            } else {
                remaining_s + 1.0
            };
            if dv < 0.0
                || left_space_m - brake_gap(v, t.decel_mps2, t.tau_s) < overtake_m
                || remaining_s < overtake_s
            {
                lc.inform(nv.name, f64::MAX, m_dir | AMBLOCKINGLEADER);
                let target = min_next.max(follow_speed(
                    t,
                    v,
                    neigh_next_gap,
                    neigh_next,
                    nt.decel_mps2,
                ));
                if target < v {
                    let decel = t
                        .decel_mps2
                        .min(MIN_FALLBEHIND_MPS2.max((v - target) / remaining_s));
                    let next_v = planned.min((v - decel).max(0.0));
                    lc.advise(veh.name, next_v, m_dir);
                    return next_v;
                }
                lc.advise(veh.name, target, m_dir);
                return planned;
            }
            if nv.waiting_s <= BLOCKER_IS_BLOCKED_S {
                lc.inform(nv.name, nv.speed_mps, m_dir | AMBLOCKINGLEADER);
            }
            return -1.0;
        }
        let target = min_next.max(follow_speed(
            t,
            v,
            neigh_next_gap,
            neigh_next,
            nt.decel_mps2,
        ));
        lc.advise(veh.name, target, m_dir);
        target.min(planned)
    }

    /// LC2013's `informFollower`: the advice to the target lane's follower of a blocked changer.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn inform_follower(
        &self,
        lc: &mut LaneChanging,
        t: &VehicleType,
        blocked: u32,
        m_dir: u32,
        follow: Option<(&Vehicle, f64)>,
        remaining_s: f64,
        planned: f64,
    ) {
        let Some((nv, gap)) = follow else {
            return;
        };
        let nt = self.type_of_any(nv);
        let nv_accel = lc.accel(nv.name, nv.speed_mps);
        if blocked & (BLOCKED_BY_LEFT_FOLLOWER | BLOCKED_BY_RIGHT_FOLLOWER) != 0 {
            if planned.max(0.0) - nv.speed_mps >= HELP_OVERTAKE_MPS {
                let needed = secure_gap_lc(nt, nv.speed_mps, planned, t.decel_mps2, nv_accel);
                if (needed - gap) / remaining_s < planned - nv.speed_mps {
                    lc.inform(
                        nv.name,
                        planned - HELP_OVERTAKE_MPS,
                        m_dir | AMBLOCKINGFOLLOWER,
                    );
                    return;
                }
            }
            let neigh_new = (nv.speed_mps - nt.decel_mps2).max(0.0);
            let dv = planned - neigh_new;
            let decel_gap = gap + dv;
            let secure = secure_gap_lc(nt, neigh_new, planned.max(0.0), t.decel_mps2, nv_accel);
            if decel_gap > 0.0 && decel_gap >= secure {
                let vsafe1 = neigh_new.max(follow_speed(
                    nt,
                    nv.speed_mps,
                    gap + planned,
                    planned,
                    t.decel_mps2,
                ));
                let vsafe = neigh_new.max(follow_speed(
                    nt,
                    nv.speed_mps,
                    gap + (planned - vsafe1),
                    planned,
                    t.decel_mps2,
                ));
                lc.inform(nv.name, vsafe, m_dir | AMBLOCKINGFOLLOWER);
            } else if dv > 0.0 && dv * remaining_s > secure - decel_gap + POSITION_EPS {
                lc.inform(nv.name, neigh_new, m_dir | AMBLOCKINGFOLLOWER);
            } else {
                // letting the follower pass first (`overtakeDistance`) is not reproduced yet
                lc.unmodelled = true;
            }
            return;
        }
        // blocked by the leader only: keep a secure gap to the follower
        let next_gap = gap + (planned - nv.speed_mps);
        let s_gap = secure_gap_lc(nt, nv.speed_mps, planned, t.decel_mps2, nv_accel);
        let vsafe = if next_gap >= s_gap {
            nv.speed_mps.max(follow_speed(
                nt,
                nv.speed_mps,
                gap + (planned - (nv.speed_mps + nt.accel_mps2).min(nt.max_speed_mps)),
                planned,
                t.decel_mps2,
            ))
        } else {
            (nv.speed_mps - nt.decel_mps2).max(0.0).max(follow_speed(
                nt,
                nv.speed_mps,
                next_gap,
                planned,
                t.decel_mps2,
            ))
        };
        lc.inform(nv.name, vsafe, m_dir);
    }
}
