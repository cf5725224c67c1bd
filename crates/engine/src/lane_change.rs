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
//! - LC2013's look-ahead speed and its urgent strategic rule: change towards the best lane once
//!   the usable distance left per lane to cross falls below the look-ahead distance;
//! - the safety check against the target lane's leader and follower on the same edge
//!   (`MSLaneChanger::checkChange` with `MSCFModel::getSecureGap`).
//!
//! Not yet: speed gain, keep right and cooperative changes (so vehicle types must switch them
//! off: `lcSpeedGain`, `lcKeepRight`, `lcCooperative` 0), the speed advices LC2013 gives the
//! blocked and blocking vehicles (`informLeader`, `informFollower`, `slowDownForBlocked`,
//! `_patchSpeed`), leaders and followers on the lanes before and after the edge, and changes on
//! any edge but a route's first. A run whose changes are never blocked is reproduced exactly
//! (`crates/engine/tests/lane_change.rs`).

use greentime_scenario::LaneId;

use crate::engine::Engine;
use crate::krauss::brake_gap;
use crate::lane::LaneQueue;
use crate::vehicle::{NEVER_LEAVES_M, Path, Vehicle, leave_at};

/// LC2013's look-ahead distance per m/s of look-ahead speed (`LOOK_FORWARD`).
const LOOK_FORWARD_S: f64 = 10.0;
/// LC2013's default `lcLookaheadLeft`: changes to the left look twice as far ahead.
const LOOKAHEAD_LEFT: f64 = 2.0;
/// How much of the last look-ahead speed LC2013 keeps when the vehicle slows down.
const LOOK_AHEAD_SPEED_MEMORY: f64 = 0.9;

/// The lane-changing state of the run: per vehicle (by name) its route and LC2013's
/// look-ahead speed.
#[derive(Debug, Clone, Default)]
pub(crate) struct LaneChanging {
    route_of: Vec<u32>,
    look_ahead_mps: Vec<f64>,
}

impl LaneChanging {
    /// A vehicle entered on `route`: its look-ahead speed starts at 0 (`LOOK_AHEAD_MIN_SPEED`).
    pub(crate) fn entered(&mut self, name: u32, route: u32) {
        let n = name as usize;
        if self.route_of.len() <= n {
            self.route_of.resize(n + 1, u32::MAX);
            self.look_ahead_mps.resize(n + 1, 0.0);
        }
        self.route_of[n] = route;
        self.look_ahead_mps[n] = 0.0;
    }

    /// LC2013's look-ahead speed after seeing `speed_mps` (updated at each evaluation).
    fn look_ahead(&mut self, name: u32, speed_mps: f64) -> f64 {
        let la = &mut self.look_ahead_mps[name as usize];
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
                let route = &routes[lc.route_of[veh.name as usize] as usize];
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
                // LC2013's `changed()`: the look-ahead speed starts afresh
                lc.look_ahead_mps[veh.name as usize] = 0.0;
                changed = true;
            }
            let t = self.type_of_any(&veh);
            dens_m[target] += t.length_m + t.min_gap_m;
            out[target].push(veh);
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
        let Some(&route) = lc.route_of.get(veh.name as usize) else {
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
        let length_with_gap = t.length_m + t.min_gap_m;
        for dir in [-1i32, 1] {
            let neigh = k as i32 + dir;
            if neigh < 0 || neigh as usize >= lanes.len() {
                continue;
            }
            let neigh = neigh as usize;
            // `_wantsChange` (a): the lanes' table entries; two equally good lanes count the
            // neighbour as the best
            let mut offset = best[k].offset;
            if offset == 0 && best[neigh].offset == 0 {
                offset = dir;
            }
            let best_k = (k as i32 + offset) as usize;
            let change_to_best = (dir < 0 && offset < 0) || (dir > 0 && offset > 0);
            // (d) the look-ahead
            let la = lc.look_ahead(veh.name, veh.speed_mps);
            let la_dist = la * LOOK_FORWARD_S * if dir < 0 { 1.0 } else { LOOKAHEAD_LEFT }
                + 2.0 * length_with_gap;
            // (e) what is left of the lane to make the change in
            let occupation = dens_m[best_k] + best[best_k].next_occupation_m;
            let usable_m = best[k].length_m - veh.pos_m - occupation;
            // (f) the urgent strategic change
            let wants = change_to_best
                && offset == best[k].offset
                && usable_m / f64::from(offset.abs()) < la_dist;
            if wants && !self.change_blocked(veh, &t, neigh, work, next, out) {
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
