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
//! - best lanes for the vehicle's route on each normal edge (`MSVehicle::updateBestLanes`: each
//!   lane's continuation length, its offset to the nearest best lane, the occupation of the
//!   lanes ahead), SUMO's order of the pass, and the change itself;
//! - `_wantsChange`: the look-ahead speed and distance; the urgent strategic change and the
//!   strategic reasons to stay; the safe speeds on both lanes (`anticipateFollowSpeed`); the
//!   speed-gain accumulators to the right and to the left and keep right's, as SUMO 1.28's
//!   truncated integers; the speed-gain, keep-right and mild strategic changes;
//! - the safety check against the target lane's leader and follower on the same edge
//!   (`MSLaneChanger::checkChange` with `MSCFModel::getSecureGap`, a braking follower's too);
//! - a blocked urgent change: `informLeader` (fall back behind the target lane's leader, or
//!   overtake it) and `informFollower` (ask the follower to brake, or keep a secure gap), and
//!   `_patchSpeed`, which applies those advices in the next move.
//!
//! Not yet: letting a blocking follower pass first (`overtakeDistance`), `slowDownForBlocked`,
//! blocker-length reservations and the cooperative changes informs trigger, followers beyond
//! the edge, overtaking on the right on roads over 60 km/h, the on-ramp rule over 80 km/h,
//! short turn lanes (under 200 m), changes on internal edges and the reset on single-lane
//! edges.
//! The runs of `crates/engine/tests/lane_change.rs` are reproduced exactly.

use greentime_scenario::LaneId;

use crate::engine::Engine;
use crate::krauss::{Krauss, POSITION_EPS, VehicleType, brake_gap};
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

// SUMO's `LaneChangeAction` bits (SUMOXMLDefinitions.h, 1.28)
const LEFT: u32 = 1 << 1;
const RIGHT: u32 = 1 << 2;
const STRATEGIC: u32 = 1 << 3;
const URGENT: u32 = 1 << 8;
const BLOCKED_BY_LEFT_LEADER: u32 = 1 << 9;
const BLOCKED_BY_LEFT_FOLLOWER: u32 = 1 << 10;
const BLOCKED_BY_RIGHT_LEADER: u32 = 1 << 11;
const BLOCKED_BY_RIGHT_FOLLOWER: u32 = 1 << 12;
const OVERLAPPING: u32 = 1 << 13;
const AMBLOCKINGLEADER: u32 = 1 << 16;
const AMBLOCKINGFOLLOWER: u32 = 1 << 17;
const MRIGHT: u32 = 1 << 18;
const MLEFT: u32 = 1 << 19;
const CHANGE_TO_HELP: u32 = 1 << 23;
const BLOCKED: u32 = BLOCKED_BY_LEFT_LEADER
    | BLOCKED_BY_LEFT_FOLLOWER
    | BLOCKED_BY_RIGHT_LEADER
    | BLOCKED_BY_RIGHT_FOLLOWER;
/// How fast a blocked changer falls back behind the target lane's leader at least, m/s².
const MIN_FALLBEHIND_MPS2: f64 = 7.0 / 3.6;
/// The speed difference that lets a changer overtake a follower it blocks, m/s.
const HELP_OVERTAKE_MPS: f64 = 10.0 / 3.6;
/// A blocker waiting longer than this is itself blocked, s.
const BLOCKER_IS_BLOCKED_S: f64 = 5.0;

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
#[derive(Debug, Clone, Default)]
struct LcState {
    route: u32,
    look_ahead_mps: f64,
    /// The speed after the previous move (for its acceleration), m/s.
    last_speed_mps: f64,
    speed_gain_left: i64,
    speed_gain_right: i64,
    keep_right: i64,
    /// The speeds advised for the next move, with who asks (`myLCAccelerationAdvices`).
    advices: Vec<(f64, u32)>,
    /// LC2013's `myOwnState`: what the vehicle wants and what others asked of it.
    own_state: u32,
}

/// The lane-changing state of the run, per vehicle (by name).
#[derive(Debug, Clone)]
pub(crate) struct LaneChanging {
    state: Vec<LcState>,
    /// The net (for the lane paths after a change).
    net: std::sync::Arc<greentime_scenario::Net>,
    /// The controlled light.
    traffic_light: String,
    /// The lanes of every normal edge with more than one, rightmost first.
    edges: Vec<Vec<LaneId>>,
    /// Per (route, first lane of an edge): the path from each lane of the edge along the rest
    /// of the route (a dead-end path where a change is still needed).
    lane_paths: std::collections::HashMap<(u32, LaneId), Vec<u32>>,
    /// Set when a blocked change took a branch of LC2013 not reproduced yet.
    pub(crate) unmodelled: bool,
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
        s.advices.clear();
        s.own_state = 0;
    }

    /// `addLCSpeedAdvice` for the vehicle's own change.
    fn advise(&mut self, name: u32, speed_mps: f64, flags: u32) {
        self.state[name as usize].advices.push((speed_mps, flags));
    }

    /// `inform`: another vehicle asks `name` for `speed_mps`.
    fn inform(&mut self, name: u32, speed_mps: f64, flags: u32) {
        if let Some(s) = self.state.get_mut(name as usize) {
            s.advices.push((speed_mps, CHANGE_TO_HELP));
            s.own_state |= flags;
        }
    }

    /// `prepareStep` after the move: the advices are spent; a strategic wish is kept.
    pub(crate) fn prepare_step(&mut self) {
        for s in &mut self.state {
            s.advices.clear();
            s.own_state = if s.own_state & STRATEGIC != 0 {
                s.own_state & (LEFT | RIGHT)
            } else {
                0
            };
        }
    }
}

impl crate::movement::SpeedPatch for LaneChanging {
    /// LC2013's `_patchSpeed` in the move after the pass: the speed between `v_min` and `v_max`
    /// the advices leave of `wanted` (the dawdled speed).
    fn patch(&self, name: u32, v_min: f64, wanted: f64, v_max: f64) -> f64 {
        let Some(s) = self.state.get(name as usize) else {
            return wanted;
        };
        if s.own_state == 0 && s.advices.is_empty() {
            return wanted;
        }
        let min = v_min.max(0.0);
        let filter = if s.own_state & LEFT != 0 { MLEFT } else { 0 }
            | if s.own_state & RIGHT != 0 { MRIGHT } else { 0 };
        let (mut v_safe, mut got_one) = (wanted, false);
        for &(v, flags) in &s.advices {
            if !(min..=v_max).contains(&v) {
                continue; // advices the step cannot follow are ignored
            }
            if flags & CHANGE_TO_HELP != 0 {
                v_safe = v_safe.min(v);
            } else if flags & filter != filter {
                continue;
            } else {
                v_safe = v_safe.min(v);
            }
            got_one = true;
        }
        if got_one {
            return v_safe;
        }
        let wants = s.own_state & (LEFT | RIGHT) != 0;
        if wants && s.own_state & BLOCKED != 0 && s.own_state & STRATEGIC != 0 {
            return (v_max + wanted) / 2.0;
        }
        if s.own_state & AMBLOCKINGLEADER != 0 {
            return (v_max + wanted) / 2.0;
        }
        wanted
    }
}

impl LaneChanging {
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
    /// Switches lane changing on (before the first step): vehicles change lanes on every edge
    /// with more than one, and may depart on a lane from which their route goes on only after
    /// a lane change (a dead-end path).
    pub fn enable_lane_changes(&mut self, scenario: &greentime_scenario::Scenario) {
        let net = &scenario.net;
        let edges = net
            .edges
            .iter()
            .filter(|e| e.lanes.len() > 1 && !net.lanes[e.lanes[0]].internal)
            .map(|e| e.lanes.clone())
            .collect();
        self.lane_changing = Some(Box::new(LaneChanging {
            net: std::sync::Arc::new(net.clone()),
            traffic_light: scenario.traffic_light.clone(),
            edges,
            state: Vec::new(),
            lane_paths: std::collections::HashMap::new(),
            unmodelled: false,
        }));
        let Some(mut routes) = self.routes.take() else {
            return;
        };
        for r in &mut routes.routes {
            for (k, p) in r.paths.iter_mut().enumerate() {
                if p.is_none() && r.lanes.len() > 1 {
                    *p = Some(self.dead_end_path(r.lanes[k]));
                }
            }
        }
        self.routes = Some(routes);
    }

    fn dead_end_path(&mut self, lane: LaneId) -> u32 {
        self.paths.push(Path {
            lanes: vec![lane],
            signal: None,
            links: Vec::new(),
            dead_end: true,
        });
        (self.paths.len() - 1) as u32
    }

    /// The paths from each lane of the edge `lanes` along the rest of `route` (cached).
    fn edge_paths(
        &mut self,
        lc: &mut LaneChanging,
        routes: &[crate::departure::RouteLanes],
        route: u32,
        lanes: &[LaneId],
    ) -> Option<Vec<u32>> {
        if let Some(p) = lc.lane_paths.get(&(route, lanes[0])) {
            return Some(p.clone());
        }
        let r = routes.get(route as usize)?;
        let edge = &lc.net.lanes[lanes[0]].edge;
        let at = r.edges.iter().position(|e| e == edge)?;
        let rest = &r.edges[at..];
        let mut out = Vec::with_capacity(lanes.len());
        for &l in lanes {
            let id = match lc.net.route_lane_path(l, rest) {
                Some(path) => {
                    let signal = path.windows(2).enumerate().find_map(|(k, w)| {
                        lc.net
                            .connections
                            .iter()
                            .find(|c| c.from == w[0] && c.via.unwrap_or(c.to) == w[1])
                            .and_then(|c| c.tl.as_ref())
                            .filter(|(tl, _)| *tl == lc.traffic_light)
                            .map(|(_, ix)| (k, *ix))
                    });
                    let links = self.right_of_way.as_ref().map_or_else(Vec::new, |row| {
                        path.windows(2)
                            .map(|w| row.link(w[0], w[1]).expect("paths follow the net's links"))
                            .collect()
                    });
                    self.paths.push(Path {
                        lanes: path,
                        signal,
                        links,
                        dead_end: false,
                    });
                    (self.paths.len() - 1) as u32
                }
                None => self.dead_end_path(l),
            };
            out.push(id);
        }
        lc.lane_paths.insert((route, lanes[0]), out.clone());
        Some(out)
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
        let edges = lc.edges.clone();
        for lanes in &edges {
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
            let paths = lc
                .route_of(veh.name)
                .and_then(|route| self.edge_paths(lc, routes, route, lanes));
            let target = match &paths {
                Some(paths) => {
                    self.lane_change_target(lc, paths, lanes, k, &veh, &work, &next, &out, &dens_m)
                }
                None => k,
            };
            if target != k {
                let path = paths.as_ref().expect("a change has paths")[target];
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

    /// `MSLaneChanger::checkChange`'s gaps: the blocked bits for a change in `dir` with the
    /// target lane's leader (placed already in this pass) and follower (not yet processed).
    fn blocked_bits(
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

    /// LC2013's `informLeader`: the speed the blocked changer plans, the advices to itself and
    /// to the target lane's leader; −1 when it means to overtake the leader.
    #[allow(clippy::too_many_arguments)]
    fn inform_leader(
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
    fn inform_follower(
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

    /// The best-lanes table of route `r` on its first edge (`MSVehicle::updateBestLanes`).
    fn best_lanes(&self, lanes: &[LaneId], paths: &[u32]) -> Vec<BestLane> {
        let mut table: Vec<BestLane> = paths
            .iter()
            .enumerate()
            .map(|(k, &p)| {
                let lane_len = self.lanes[lanes[k]].length_m;
                let p = &self.paths[p as usize];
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

/// `MSCFModel::getSecureGap` during the lane-change pass: a follower that is braking (its last
/// acceleration `accel_mps2` below zero) needs only the gap its present braking leaves.
fn secure_gap_lc(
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
