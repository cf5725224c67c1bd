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

mod best_lanes;
mod inform;
mod safety;
mod wants;

use greentime_scenario::LaneId;

use safety::{follow_speed, safe_follow_speed, secure_gap, secure_gap_lc};

use crate::engine::Engine;
use crate::krauss::POSITION_EPS;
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

    /// Whether a blocked change took a branch of LC2013 the engine does not reproduce yet (so
    /// that the run may differ from SUMO's from there on).
    pub fn lane_changes_left_the_model(&self) -> bool {
        self.lane_changing.as_ref().is_some_and(|lc| lc.unmodelled)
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
}
