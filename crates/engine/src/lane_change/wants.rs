//! LC2013's decision (`MSLCM_LC2013::_wantsChange`): strategic, speed-gain, keep-right and
//! mild strategic changes for one candidate of the pass.

use greentime_scenario::LaneId;

use super::*;
use crate::engine::Engine;
use crate::krauss::brake_gap;
use crate::vehicle::Vehicle;

impl Engine {
    /// The lane (index into `lanes`) the candidate `veh` from lane `k` ends the pass on.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn lane_change_target(
        &self,
        lc: &mut LaneChanging,
        paths: &[u32],
        lanes: &[LaneId],
        k: usize,
        veh: &Vehicle,
        work: &[Vec<Vehicle>],
        next: &[usize],
        out: &[Vec<Vehicle>],
        dens_m: &[f64],
    ) -> usize {
        let best = self.best_lanes(lanes, paths);
        let t = *self.type_of_any(veh);
        let lcp = self
            .types
            .get(veh.vt as usize)
            .or(self.types.first())
            .map_or_else(Lc2013::default, |d| d.lc);
        let (thr_right, thr_left) = lcp.thresholds();
        let length_with_gap = t.length_m + t.min_gap_m;
        let v = veh.speed_mps;
        // the leader on the own lane (already placed in this pass) and on each neighbour lane
        // `getRealLeader`: the nearest vehicle ahead on the lane in this pass, else, within
        // the braking distance of the lane's end, the first one on the lanes after it along
        // the path the ego would drive from that lane (`getLeaderOnConsecutive`)
        let leader_of = |lane: usize| {
            if let Some(l) = out[lane].last() {
                let lt = self.type_of_any(l);
                return Some((l, l.pos_m - lt.length_m - veh.pos_m - t.min_gap_m));
            }
            let path = paths[lane];
            let mut seen = self.lanes[lanes[lane]].length_m - veh.pos_m;
            let dist = brake_gap(veh.speed_mps, t.decel_mps2, t.tau_s) + t.min_gap_m;
            if seen > dist {
                return None;
            }
            let mut found: Option<(&Vehicle, f64)> = None;
            for &next in self.paths[path as usize].lanes.iter().skip(1) {
                let nl = &self.lanes[next];
                // a vehicle on a sibling internal lane that has not yet diverged from this one
                // leads too (`MSLink::getLeaderInfo`, same source)
                for sib in &nl.siblings {
                    let to_divergence = seen + nl.length_m - sib.behind_divergence_m;
                    if to_divergence < 0.0 {
                        continue;
                    }
                    for l in self.lanes[sib.lane].vehicles.as_slice() {
                        let lt = self.type_of_any(l);
                        let behind = sib.foe_diverged_at_m - (l.pos_m - lt.length_m);
                        if behind < 0.0 {
                            continue;
                        }
                        let gap = to_divergence - t.min_gap_m - behind;
                        if found.is_none_or(|(_, g)| gap < g) {
                            found = Some((l, gap));
                        }
                    }
                }
                if let Some(l) = nl.vehicles.back() {
                    let lt = self.type_of_any(l);
                    let gap = seen + l.pos_m - lt.length_m - t.min_gap_m;
                    if found.is_none_or(|(_, g)| gap < g) {
                        found = Some((l, gap));
                    }
                    return found;
                }
                if found.is_some() {
                    return found;
                }
                seen += nl.length_m;
                if seen > dist {
                    break;
                }
            }
            found
        };
        let leader = leader_of(k);
        for dir in [-1i32, 1] {
            let neigh = k as i32 + dir;
            if neigh < 0 || neigh as usize >= lanes.len() {
                continue;
            }
            let neigh = neigh as usize;
            let right = dir < 0;
            let neigh_lead = leader_of(neigh);
            let neigh_follow = work[neigh].get(next[neigh]).map(|f| {
                let ft = self.type_of_any(f);
                (f, veh.pos_m - t.length_m - f.pos_m - ft.min_gap_m)
            });
            let blocked = self.blocked_bits(lc, veh, &t, dir, neigh_lead, neigh_follow);
            // `_wantsChange` (a): the lanes' table entries; two equally good lanes count the
            // neighbour as the best
            let mut offset = best[k].offset;
            if offset == 0 && best[neigh].offset == 0 {
                offset = dir;
            }
            let best_k = (k as i32 + offset) as usize;
            let change_to_best = (right && offset < 0) || (!right && offset > 0);
            let current_m = best[k].length_m;
            let neigh_m = best[neigh].length_m;
            // (d) the look-ahead
            let la = lc.look_ahead(veh.name, v);
            let la_dist =
                la * LOOK_FORWARD_S * lcp.strategic * if right { 1.0 } else { lcp.lookahead_left }
                    + 2.0 * length_with_gap;
            // (e) what is left of the lanes
            let occupation = |j: usize| dens_m[j] + best[j].next_occupation_m;
            let usable_m = current_m - veh.pos_m - occupation(best_k);
            let max_jam = occupation(neigh).max(occupation(k));
            let neigh_left_m = (neigh_m - veh.pos_m - max_jam).max(0.0);
            // (f) strategic: the urgent change, or staying because the way back would be short
            let want = if change_to_best
                && offset == best[k].offset
                && usable_m / f64::from(offset.abs()) < la_dist
            {
                if blocked != 0 {
                    // (g) urgent but blocked: ask the neighbours for a gap
                    let left_space_m = current_m - veh.pos_m;
                    let remaining_lanes = f64::from(offset.abs().max(1));
                    let remaining_s =
                        (left_space_m / la.max(0.001) / remaining_lanes / 2.0).max(0.001);
                    let m_dir = if right { MRIGHT } else { MLEFT };
                    let planned = self.inform_leader(
                        lc,
                        veh,
                        &t,
                        blocked,
                        m_dir,
                        neigh_lead,
                        remaining_s,
                        left_space_m,
                    );
                    if planned >= 0.0 {
                        self.inform_follower(
                            lc,
                            &t,
                            blocked,
                            m_dir,
                            neigh_follow,
                            remaining_s,
                            planned,
                        );
                    }
                    let lca = if right { RIGHT } else { LEFT };
                    lc.state[veh.name as usize].own_state |= lca | STRATEGIC | URGENT | blocked;
                }
                true
            } else if (!change_to_best && neigh_left_m / f64::from(offset.abs() + 2) < la_dist)
                || (offset == 0 && neigh_left_m * 2.0 < la_dist)
            {
                continue; // LCA_STAY
            } else {
                // (h) the safe speeds on both lanes
                let v_max = self.vehicle_limit(lanes[k], veh);
                let neigh_v_max = self.vehicle_limit(lanes[neigh], veh);
                let accelerating = [leader, neigh_lead]
                    .iter()
                    .flatten()
                    .any(|(l, _)| lc.accel(l.name, l.speed_mps) > 0.0);
                let anticipate = |lead: Option<(&Vehicle, f64)>, dist_m: f64, v_cap: f64| {
                    let vs = match lead {
                        None if accelerating => follow_speed(&t, v, dist_m, 0.0, 0.0),
                        None => crate::krauss::v_stop(dist_m, t.decel_mps2, t.tau_s),
                        Some((l, gap)) => {
                            let ld = self.type_of_any(l).decel_mps2;
                            if accelerating {
                                follow_speed(&t, v, gap, l.speed_mps, ld)
                            } else {
                                safe_follow_speed(&t, gap, l.speed_mps, ld)
                            }
                        }
                    };
                    v_cap.min(vs)
                };
                let this_safe = anticipate(leader, current_m, v_max);
                let neigh_safe = anticipate(neigh_lead, neigh_m, neigh_v_max);
                let relative_gain = (neigh_safe - this_safe) / neigh_safe.max(10.0);
                let st = &mut lc.state[veh.name as usize];
                if right {
                    // (m) speed gain to the right, and keep right
                    if this_safe - RIGHT_LANE_SLACK_MPS > neigh_safe {
                        st.speed_gain_right = (st.speed_gain_right as f64 * 0.5) as i64;
                    } else {
                        st.speed_gain_right += (relative_gain * HYST_PRECISION) as i64;
                        let road_factor = v_max / self.lanes[lanes[k]].speed_mps;
                        let acceptance_s =
                            KEEP_RIGHT_ACCEPTANCE_S_PER_MPS * road_factor * v.max(1.0);
                        let mut full_gap_m =
                            (neigh_m - brake_gap(v_max, t.decel_mps2, t.tau_s)).max(0.0);
                        let mut full_s = acceptance_s.min(full_gap_m / v_max);
                        if let Some((l, gap)) = neigh_lead
                            && l.speed_mps < v_max
                        {
                            let ld = self.type_of_any(l).decel_mps2;
                            full_gap_m = full_gap_m
                                .min(gap - secure_gap(&t, v_max, l.speed_mps, ld))
                                .max(0.0);
                            full_s = full_s.min(full_gap_m / (v_max - l.speed_mps));
                        }
                        let delta = thr_right as f64 * (full_s / acceptance_s) / 5.0;
                        st.keep_right -= delta as i64;
                        if ((st.keep_right as f64 * lcp.keep_right) as i64) < -thr_right {
                            if blocked == 0 {
                                return neigh;
                            }
                            continue;
                        }
                        if st.speed_gain_right > thr_right
                            && neigh_m / v.max(0.1) > SPEED_GAIN_REMAIN_S
                        {
                            if blocked == 0 {
                                return neigh;
                            }
                            continue;
                        }
                    }
                } else {
                    // (n) speed gain to the left
                    if this_safe > neigh_safe {
                        st.speed_gain_left = (st.speed_gain_left as f64 * 0.5) as i64;
                    } else if this_safe == neigh_safe {
                        st.speed_gain_left = (st.speed_gain_left as f64 * 0.8) as i64;
                    } else {
                        st.speed_gain_left += (relative_gain * HYST_PRECISION) as i64;
                    }
                    if st.speed_gain_left > thr_left
                        && relative_gain > crate::krauss::EPS
                        && neigh_m / v.max(0.1) > SPEED_GAIN_REMAIN_S
                    {
                        if blocked == 0 {
                            return neigh;
                        }
                        continue;
                    }
                }
                // (o) the mild strategic change
                let gain = if right {
                    st.speed_gain_right
                } else {
                    st.speed_gain_left
                };
                change_to_best
                    && offset == best[k].offset
                    && lcp.strategic >= 0.0
                    && relative_gain >= 0.0
                    && gain > 0
            };
            if want && blocked == 0 {
                return neigh;
            }
        }
        k
    }
}
