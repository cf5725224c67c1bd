//! Lane changing, as SUMO 1.28's `MSLaneChanger` drives its default model `MSLCM_LC2013` with
//! instantaneous changes (`lanechange.duration` 0, no sublane model).
//!
//! After every vehicle has moved, each edge with more than one lane takes its vehicles front to
//! back across its lanes (the frontmost unprocessed vehicle of any lane next; on equal positions
//! the lower lane index first). A vehicle first looks right, then left. It changes when LC2013
//! wants the change and the gaps to the leader and follower on the target lane are safe; it
//! keeps its position and speed and continues on the target lane's path.
//!
//! **What is reproduced so far** (the rest of LC2013 is issue 13's next step, and the scenario
//! refusals keep every run that needs it on SUMO):
//! - best lanes for the vehicle's route on its first edge (`MSVehicle::updateBestLanes`: each
//!   lane's continuation length, its offset to the nearest best lane, the occupation of the
//!   lanes ahead), SUMO's order of the pass, and the change itself;
//! - `_wantsChange`: the look-ahead speed and distance; the urgent strategic change and the
//!   strategic reasons to stay; the safe speeds on both lanes (`anticipateFollowSpeed`); the
//!   speed-gain accumulators to the right and to the left and keep right's, as SUMO 1.28's
//!   truncated integers; the speed-gain, keep-right and mild strategic changes;
//! - the safety check against the target lane's leader and follower on the same edge
//!   (`MSLaneChanger::checkChange` with `MSCFModel::getSecureGap`).
//!
//! Not yet: what a blocked change does — the speed advices to the blocked changer and the
//! vehicles blocking it (`informLeader`, `informFollower`, `slowDownForBlocked`, `_patchSpeed`
//! in the next step's speed) and the cooperative changes they trigger — the secure gap of a
//! braking follower, leaders and followers beyond the edge, overtaking on the right on roads
//! over 60 km/h, the on-ramp rule over 80 km/h, short turn lanes (under 200 m), and changes on
//! any edge but a route's first. Runs whose changes are never blocked are reproduced exactly
//! (`crates/engine/tests/lane_change.rs`).

use greentime_scenario::LaneId;

use crate::engine::Engine;
use crate::krauss::brake_gap;
use crate::lane::LaneQueue;
use crate::vehicle::{NEVER_LEAVES_M, Path, Vehicle, leave_at};

/// LC2013's look-ahead distance per m/s of look-ahead speed (`LOOK_FORWARD`).
const LOOK_FORWARD_S: f64 = 10.0;
/// How much of the last look-ahead speed LC2013 keeps when the vehicle slows down.
const LOOK_AHEAD_SPEED_MEMORY: f64 = 0.9;

/// LC2013's accumulators are integers in units of 1e-7 (`HYST_PRECISION`), truncated at
/// every update (SUMO 1.28).
const HYST_PRECISION: f64 = 1e7;
/// Below this difference in safe speed the right lane stops losing appeal, m/s (5 km/h).
const RIGHT_LANE_SLACK_MPS: f64 = 5.0 / 3.6;
/// A speed-gain change needs this many seconds of driving left on the target lane
/// (`lcSpeedGainRemainTime`).
const SPEED_GAIN_REMAIN_S: f64 = 20.0;
/// Keep right's acceptance time per m/s of speed (`lcKeepRightAcceptanceTime` −1).
const KEEP_RIGHT_ACCEPTANCE_S_PER_MPS: f64 = 7.0;

/// LC2013's parameters of a vehicle type: its vType's `lc*` attributes, SUMO's defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Lc2013 {
    /// `lcStrategic`.
    pub(crate) strategic: f64,
    /// `lcSpeedGain`.
    pub(crate) speed_gain: f64,
    /// `lcKeepRight`.
    pub(crate) keep_right: f64,
    /// `lcLookaheadLeft`.
    pub(crate) lookahead_left: f64,
    /// `lcSpeedGainRight`.
    pub(crate) speed_gain_right: f64,
}

impl Default for Lc2013 {
    fn default() -> Lc2013 {
        Lc2013 {
            strategic: 1.0,
            speed_gain: 1.0,
            keep_right: 1.0,
            lookahead_left: 2.0,
            speed_gain_right: 0.1,
        }
    }
}

impl Lc2013 {
    /// The parameters a vType's attributes give (the others at their defaults).
    pub(crate) fn from_attributes(attributes: &[(String, String)]) -> Lc2013 {
        let mut p = Lc2013::default();
        for (k, v) in attributes {
            let Ok(x) = v.trim().parse::<f64>() else {
                continue;
            };
            match k.as_str() {
                "lcStrategic" => p.strategic = x,
                "lcSpeedGain" => p.speed_gain = x,
                "lcKeepRight" => p.keep_right = x,
                "lcLookaheadLeft" => p.lookahead_left = x,
                "lcSpeedGainRight" => p.speed_gain_right = x,
                _ => {}
            }
        }
        p
    }

    /// The speed-gain thresholds (right, left) in accumulator units (`initDerivedParameters`).
    fn thresholds(&self) -> (i64, i64) {
        if self.speed_gain <= 0.0 {
            return (i64::MAX, i64::MAX);
        }
        (
            ((0.2 / self.speed_gain_right) / self.speed_gain * HYST_PRECISION) as i64,
            (0.2 / self.speed_gain * HYST_PRECISION) as i64,
        )
    }
}

/// LC2013's state of one vehicle.
#[derive(Debug, Clone, Copy, Default)]
struct LcState {
    route: u32,
    look_ahead_mps: f64,
    /// The speed after the previous move (for its acceleration), m/s.
    last_speed_mps: f64,
    speed_gain_left: i64,
    speed_gain_right: i64,
    keep_right: i64,
}

/// The lane-changing state of the run, per vehicle (by name).
#[derive(Debug, Clone, Default)]
pub(crate) struct LaneChanging {
    state: Vec<LcState>,
}

impl LaneChanging {
    /// A vehicle entered on `route` at `speed_mps`: LC2013's state starts at 0.
    pub(crate) fn entered(&mut self, name: u32, route: u32, speed_mps: f64) {
        let n = name as usize;
        if self.state.len() <= n {
            self.state.resize(
                n + 1,
                LcState {
                    route: u32::MAX,
                    ..LcState::default()
                },
            );
        }
        self.state[n] = LcState {
            route,
            last_speed_mps: speed_mps,
            ..LcState::default()
        };
    }

    fn route_of(&self, name: u32) -> Option<u32> {
        self.state
            .get(name as usize)
            .map(|s| s.route)
            .filter(|&r| r != u32::MAX)
    }

    /// LC2013's `changed()`: a vehicle that changed lanes starts afresh.
    fn changed(&mut self, name: u32) {
        let s = &mut self.state[name as usize];
        s.look_ahead_mps = 0.0;
        s.speed_gain_left = 0;
        s.speed_gain_right = 0;
        s.keep_right = 0;
    }

    /// The acceleration in the last move of the vehicle `name` now at `speed_mps`.
    fn accel(&self, name: u32, speed_mps: f64) -> f64 {
        self.state
            .get(name as usize)
            .map_or(0.0, |s| speed_mps - s.last_speed_mps)
    }

    /// LC2013's look-ahead speed after seeing `speed_mps` (updated at each evaluation).
    fn look_ahead(&mut self, name: u32, speed_mps: f64) -> f64 {
        let la = &mut self.state[name as usize].look_ahead_mps;
        *la = if speed_mps > *la {
            speed_mps
        } else {
            (LOOK_AHEAD_SPEED_MEMORY * *la + (1.0 - LOOK_AHEAD_SPEED_MEMORY) * speed_mps).max(0.0)
        };
        *la
    }
}

/// One lane of an edge in the best-lanes table of a vehicle's route.
#[derive(Debug, Clone, Copy)]
struct BestLane {
    /// How far the route can be driven from the lane's start without another change, m.
    length_m: f64,
    /// Lanes to the best lane: negative to the right.
    offset: i32,
    /// Brutto length of the vehicles on the lanes ahead along the continuation, m.
    next_occupation_m: f64,
}

impl Engine {
    /// Switches lane changing on (before the first step): a vehicle may then depart on, and
    /// change from, a lane from which its route goes on only after a lane change (a dead-end
    /// path).
    pub fn enable_lane_changes(&mut self) {
        let Some(mut routes) = self.routes.take() else {
            return;
        };
        for r in &mut routes.routes {
            for (k, p) in r.paths.iter_mut().enumerate() {
                if p.is_none() && r.lanes.len() > 1 {
                    self.paths.push(Path {
                        lanes: vec![r.lanes[k]],
                        signal: None,
                        links: Vec::new(),
                        dead_end: true,
                    });
                    *p = Some((self.paths.len() - 1) as u32);
                }
            }
        }
        self.routes = Some(routes);
        self.lane_changing = Some(Box::default());
    }

    /// The lane-change pass after the move (`MSEdgeControl::changeLanes`).
    pub(crate) fn change_lanes(&mut self) {
        let Some(mut lc) = self.lane_changing.take() else {
            return;
        };
        let Some(routes) = self.routes.take() else {
            self.lane_changing = Some(lc);
            return;
        };
        let mut edges: Vec<&[LaneId]> = routes
            .routes
            .iter()
            .map(|r| r.lanes.as_slice())
            .filter(|l| l.len() > 1)
            .collect();
        edges.sort_unstable();
        edges.dedup();
        for lanes in edges {
            self.change_on_edge(&mut lc, &routes.routes, lanes);
        }
        self.routes = Some(routes);
        self.lane_changing = Some(lc);
    }

    /// `MSLaneChanger::laneChange` on the edge whose lanes are `lanes` (rightmost first).
    fn change_on_edge(
        &mut self,
        lc: &mut LaneChanging,
        routes: &[crate::departure::RouteLanes],
        lanes: &[LaneId],
    ) {
        let n = lanes.len();
        if lanes.iter().all(|&l| self.lanes[l].vehicles.is_empty()) {
            return;
        }
        let work: Vec<Vec<Vehicle>> = lanes
            .iter()
            .map(|&l| self.lanes[l].vehicles.as_slice().to_vec())
            .collect();
        let mut next = vec![0usize; n];
        let mut out: Vec<Vec<Vehicle>> = vec![Vec::new(); n];
        // brutto length of the vehicles already placed on each lane in this pass
        let mut dens_m = vec![0.0f64; n];
        let mut changed = false;
        loop {
            // the frontmost unprocessed vehicle of the edge (ties: the lower lane)
            let mut cand: Option<usize> = None;
            for k in 0..n {
                if let Some(v) = work[k].get(next[k])
                    && cand.is_none_or(|c| work[c][next[c]].pos_m < v.pos_m)
                {
                    cand = Some(k);
                }
            }
            let Some(k) = cand else { break };
            let mut veh = work[k][next[k]].clone();
            next[k] += 1;
            let target =
                self.lane_change_target(lc, routes, lanes, k, &veh, &work, &next, &out, &dens_m);
            if target != k {
                let route = &routes[lc.route_of(veh.name).expect("a changer has a route") as usize];
                let path = route.paths[target].expect("every lane of a changing edge has a path");
                let p = &self.paths[path as usize];
                veh.path = path;
                veh.idx = 0;
                veh.leave_at_m = if p.dead_end {
                    NEVER_LEAVES_M
                } else {
                    leave_at(self.lanes[lanes[target]].length_m, p.lanes.len() == 1)
                };
                veh.limit_mps = self.vehicle_limit(lanes[target], &veh);
                lc.changed(veh.name);
                changed = true;
            }
            let t = self.type_of_any(&veh);
            dens_m[target] += t.length_m + t.min_gap_m;
            out[target].push(veh);
        }
        for vehicles in &out {
            for v in vehicles {
                if let Some(s) = lc.state.get_mut(v.name as usize) {
                    s.last_speed_mps = v.speed_mps;
                }
            }
        }
        if changed {
            for (k, vehicles) in out.into_iter().enumerate() {
                let lane = &mut self.lanes[lanes[k]];
                lane.halting = vehicles
                    .iter()
                    .map(|v| u32::from(v.speed_mps < crate::krauss::HALTING_SPEED_MPS))
                    .sum();
                lane.waiting_sum_s = vehicles.iter().map(|v| v.waiting_s).sum();
                lane.vehicles = LaneQueue::from_vec(vehicles);
            }
        }
    }

    /// The lane (index into `lanes`) the candidate `veh` from lane `k` ends the pass on.
    #[allow(clippy::too_many_arguments)]
    fn lane_change_target(
        &self,
        lc: &mut LaneChanging,
        routes: &[crate::departure::RouteLanes],
        lanes: &[LaneId],
        k: usize,
        veh: &Vehicle,
        work: &[Vec<Vehicle>],
        next: &[usize],
        out: &[Vec<Vehicle>],
        dens_m: &[f64],
    ) -> usize {
        let Some(route) = lc.route_of(veh.name) else {
            return k;
        };
        let Some(r) = routes.get(route as usize) else {
            return k;
        };
        if r.lanes != lanes || veh.idx != 0 {
            return k;
        }
        let best = self.best_lanes(r);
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
        let leader_of = |lane: usize| {
            out[lane].last().map(|l| {
                let lt = self.type_of_any(l);
                (l, l.pos_m - lt.length_m - veh.pos_m - t.min_gap_m)
            })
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
                            if !self.change_blocked(veh, &t, neigh, work, next, out) {
                                return neigh;
                            }
                            continue;
                        }
                        if st.speed_gain_right > thr_right
                            && neigh_m / v.max(0.1) > SPEED_GAIN_REMAIN_S
                        {
                            if !self.change_blocked(veh, &t, neigh, work, next, out) {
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
                        if !self.change_blocked(veh, &t, neigh, work, next, out) {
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
            if want && !self.change_blocked(veh, &t, neigh, work, next, out) {
                return neigh;
            }
        }
        k
    }

    /// `MSLaneChanger::checkChange`'s gaps: whether the target lane's leader (placed already in
    /// this pass) or follower (not yet processed) is too close.
    fn change_blocked(
        &self,
        veh: &Vehicle,
        t: &crate::krauss::VehicleType,
        target: usize,
        work: &[Vec<Vehicle>],
        next: &[usize],
        out: &[Vec<Vehicle>],
    ) -> bool {
        if let Some(leader) = out[target].last() {
            let lt = self.type_of_any(leader);
            let gap = leader.pos_m - lt.length_m - veh.pos_m - t.min_gap_m;
            if gap < 0.0 || gap < secure_gap(t, veh.speed_mps, leader.speed_mps, lt.decel_mps2) {
                return true;
            }
        }
        if let Some(follower) = work[target].get(next[target]) {
            let ft = self.type_of_any(follower);
            let gap = veh.pos_m - t.length_m - follower.pos_m - ft.min_gap_m;
            if gap < 0.0 || gap < secure_gap(ft, follower.speed_mps, veh.speed_mps, t.decel_mps2) {
                return true;
            }
        }
        false
    }

    /// The best-lanes table of route `r` on its first edge (`MSVehicle::updateBestLanes`).
    fn best_lanes(&self, r: &crate::departure::RouteLanes) -> Vec<BestLane> {
        let mut table: Vec<BestLane> = r
            .paths
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let lane_len = self.lanes[r.lanes[k]].length_m;
                let Some(p) = p.map(|p| &self.paths[p as usize]) else {
                    return BestLane {
                        length_m: lane_len,
                        offset: 0,
                        next_occupation_m: 0.0,
                    };
                };
                if p.dead_end {
                    return BestLane {
                        length_m: lane_len,
                        offset: 0,
                        next_occupation_m: 0.0,
                    };
                }
                // the continuation counts the route's normal lanes, not the junction's
                let ahead = p.lanes.iter().skip(1).filter(|&&l| !self.lanes[l].internal);
                let length_m =
                    lane_len + ahead.clone().map(|&l| self.lanes[l].length_m).sum::<f64>();
                let next_occupation_m = ahead
                    .flat_map(|&l| self.lanes[l].vehicles.as_slice())
                    .map(|v| {
                        let t = self.type_of_any(v);
                        t.length_m + t.min_gap_m
                    })
                    .sum();
                BestLane {
                    length_m,
                    offset: 0,
                    next_occupation_m,
                }
            })
            .collect();
        let best_len = table.iter().map(|b| b.length_m).fold(0.0, f64::max);
        let first = table
            .iter()
            .position(|b| b.length_m == best_len)
            .unwrap_or(0);
        let last = table
            .iter()
            .rposition(|b| b.length_m == best_len)
            .unwrap_or(0);
        for (k, b) in table.iter_mut().enumerate() {
            if b.length_m < best_len {
                let to_first = first as i32 - k as i32;
                let to_last = last as i32 - k as i32;
                b.offset = if to_first.abs() <= to_last.abs() {
                    to_first
                } else {
                    to_last
                };
            }
        }
        table
    }
}

/// `maximumSafeFollowSpeed` during the lane-change pass: the speed that stops behind a
/// leader at `leader_mps`, `gap_m` ahead, that brakes with `leader_decel_mps2`.
fn safe_follow_speed(
    t: &crate::krauss::VehicleType,
    gap_m: f64,
    leader_mps: f64,
    leader_decel_mps2: f64,
) -> f64 {
    let b = t.decel_mps2.max(leader_decel_mps2);
    crate::krauss::v_stop(gap_m + brake_gap(leader_mps, b, 0.0), t.decel_mps2, t.tau_s)
}

/// Krauss's `followSpeed`: the safe follow speed within the next step's acceleration.
fn follow_speed(
    t: &crate::krauss::VehicleType,
    v: f64,
    gap_m: f64,
    leader_mps: f64,
    leader_decel_mps2: f64,
) -> f64 {
    safe_follow_speed(t, gap_m, leader_mps, leader_decel_mps2)
        .min((v + t.accel_mps2).min(t.max_speed_mps))
}

/// `MSCFModel::getSecureGap` of a follower of type `t` at `speed_mps` behind a leader at
/// `leader_mps` that can brake with `leader_decel_mps2`.
fn secure_gap(
    t: &crate::krauss::VehicleType,
    speed_mps: f64,
    leader_mps: f64,
    leader_decel_mps2: f64,
) -> f64 {
    let max_decel = t.decel_mps2.max(leader_decel_mps2);
    let leader_brake = brake_gap(leader_mps, max_decel, 0.0);
    (brake_gap(speed_mps, t.decel_mps2, t.tau_s) - leader_brake).max(0.0)
}
