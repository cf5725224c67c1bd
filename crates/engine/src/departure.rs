//! Departures from route files, as SUMO 1.28 inserts them (`MSInsertionControl::emitVehicles`,
//! `MSEdge::getDepartLane`, `MSLane::insertVehicle` / `isInsertionSuccess`): each step the
//! vehicles that failed before, then those now due, in load order; each picks its lane by its
//! `departLane` rule, its position and speed by `departPos` and `departSpeed`, and enters if
//! that is safe (a patchable speed is lowered to the safe one instead); a failure blocks its
//! lane for the rest of the step.

use std::collections::{HashMap, VecDeque};

use greentime_scenario::routes::Realisation;
use greentime_scenario::routes::depart::{DepartLane, DepartPos, DepartSpeed};
use greentime_scenario::{EmissionClass, LaneId, Scenario};
use rand::RngExt;
use rand_distr::{Distribution, Normal};

use crate::emissions::Emitter;
use crate::engine::{Engine, TypeData};
use crate::krauss::{HALTING_SPEED_MPS, Krauss, MinMax2, POSITION_EPS, brake_gap, v_stop};
use crate::vehicle::{NEVER_LEAVES_M, Vehicle, leave_at};

/// The lanes a route can start on and the lane path from each.
#[derive(Debug, Clone)]
pub(crate) struct RouteLanes {
    /// The first edge's lanes, rightmost first.
    pub(crate) lanes: Vec<LaneId>,
    /// For each of `lanes`, the engine path a vehicle starting there drives (`None` when the
    /// lane does not lead to the route's next edge: with lane changes on, a dead-end path).
    pub(crate) paths: Vec<Option<u32>>,
    /// Whether the route has a next edge.
    continues: bool,
    /// Bit `k`: lane `k` leads to the route's next edge.
    leading: u64,
    /// The route's edges.
    pub(crate) edges: Vec<String>,
}

/// A route-file vehicle waiting to enter.
#[derive(Debug, Clone)]
pub(crate) struct RoutePending {
    route: u32,
    /// Bit `k`: lane `k` of the first edge allows the vehicle's class.
    allowed: u64,
    vt: u16,
    lane: DepartLane,
    pos: DepartPos,
    speed: DepartSpeed,
    speed_factor: f64,
    name: u32,
    due_s: u32,
}

/// The route files' vehicles not yet in the network.
#[derive(Debug, Clone, Default)]
pub(crate) struct RouteDepartures {
    pub(crate) routes: Vec<RouteLanes>,
    /// Not yet due, in SUMO's order.
    upcoming: VecDeque<RoutePending>,
    /// Due but not inserted (tried first each step, in order).
    waiting: Vec<RoutePending>,
    /// Lanes on which an insertion failed this step.
    failed: Vec<LaneId>,
}

/// The lane indices of a mask, rightmost first.
fn lanes_of(mask: u64) -> impl Iterator<Item = usize> {
    (0..64).filter(move |k| mask & (1 << k) != 0)
}

/// Draws a speed factor from a type's distribution: normal, redrawn into its bounds, rounded to
/// 4 decimals (SUMO's `computeChosenSpeedDeviation`); the mean when it has no deviation.
fn draw_factor(t: &greentime_scenario::VehicleType, rng: &mut rand_pcg::Pcg64Mcg) -> f64 {
    if t.speed_dev <= 0.0 {
        return t.speed_factor_mean;
    }
    let normal = Normal::new(t.speed_factor_mean, t.speed_dev).expect("finite deviation");
    for _ in 0..10_000 {
        let x: f64 = normal.sample(rng);
        if (t.speed_factor_min..=t.speed_factor_max).contains(&x) {
            return (x * 10_000.0).round() / 10_000.0;
        }
    }
    t.speed_factor_mean
}

impl Engine {
    /// Registers a realisation's types and routes and queues its vehicles; the speed factors are
    /// drawn now, in departure order.
    pub(crate) fn add_route_departures(&mut self, scenario: &Scenario, real: Realisation) {
        let net = &scenario.net;
        self.types = real
            .types
            .iter()
            .map(|t| {
                let emitter = Emitter::new(
                    t.emission.unwrap_or(EmissionClass::PassengerPetrolEuro4),
                    t.mass_kg,
                    t.front_area_m2,
                );
                let mut data = TypeData::new(t.params, emitter, &t.vclass);
                data.lc = crate::lane_change::Lc2013::from_attributes(&t.attributes);
                data
            })
            .collect();
        let used: Vec<u32> = {
            let mut u: Vec<u32> = real.departures.iter().map(|d| d.vtype as u32).collect();
            u.sort_unstable();
            u.dedup();
            u
        };
        // one passenger type: the fast path of the study's runs
        let single = used.len() <= 1
            && used
                .first()
                .is_none_or(|&t| self.types[t as usize].emitter == Emitter::passenger());
        if single && let Some(&t) = used.first() {
            self.vtype = self.types[t as usize].params;
            self.bounds = self.types[t as usize].bounds;
        }
        self.mixed = !single;
        self.max_length_m = self
            .types
            .iter()
            .map(|t| t.params.length_m)
            .fold(0.0, f64::max);
        let mut route_ids: HashMap<Vec<String>, u32> = HashMap::new();
        let mut path_ids: HashMap<Vec<LaneId>, u32> = HashMap::new();
        self.permissions = net.lanes.clone();
        let mut routes = RouteDepartures::default();
        for d in real.departures {
            let key: Vec<String> = d.edges.to_vec();
            let route = match route_ids.get(&key) {
                Some(&r) => r,
                None => {
                    let lanes_of =
                        |e: &str| net.edge(e).map(|e| e.lanes.clone()).unwrap_or_default();
                    let lanes = lanes_of(&key[0]);
                    let paths: Vec<Option<u32>> = lanes
                        .iter()
                        .map(|&l| {
                            let path = net.route_lane_path(l, &key)?;
                            Some(self.path_id(&mut path_ids, scenario, &path))
                        })
                        .collect();
                    let leading = paths
                        .iter()
                        .enumerate()
                        .filter(|(_, p)| p.is_some())
                        .fold(0u64, |m, (k, _)| m | (1 << k));
                    routes.routes.push(RouteLanes {
                        lanes,
                        paths,
                        continues: key.len() >= 2,
                        leading,
                        edges: key.clone(),
                    });
                    let r = (routes.routes.len() - 1) as u32;
                    route_ids.insert(key, r);
                    r
                }
            };
            let params = self.types[d.vtype].params;
            let speed_factor = d
                .speed_factor
                .unwrap_or_else(|| draw_factor(&params, &mut self.rng_speed));
            self.names.push(d.id.clone());
            let vclass = &self.types[d.vtype].vclass;
            let allowed = routes.routes[route as usize]
                .lanes
                .iter()
                .enumerate()
                .filter(|(k, l)| {
                    *k < 64 && self.permissions.get(**l).is_none_or(|l| l.allows(vclass))
                })
                .fold(0u64, |m, (k, _)| m | (1 << k));
            routes.upcoming.push_back(RoutePending {
                route,
                allowed,
                vt: if self.mixed { d.vtype as u16 } else { 0 },
                lane: d.lane,
                pos: d.pos,
                speed: d.speed,
                speed_factor,
                name: (self.names.len() - 1) as u32,
                due_s: d.depart_step_s(),
            });
        }
        if !self.mixed {
            // the fast path reads the engine's own type as types[0]
            let t = used.first().map_or(0, |&t| t as usize);
            self.types = vec![self.types[t].clone()];
        }
        self.routes = Some(routes);
    }

    /// Inserts the route vehicles that can enter now; returns (departed, of them halting).
    pub(crate) fn insert_routes(&mut self) -> (u32, u32) {
        let mut routes = self.routes.take().expect("a route demand");
        let now = self.time_s;
        while routes.upcoming.front().is_some_and(|p| p.due_s <= now) {
            let p = routes.upcoming.pop_front().expect("checked");
            routes.waiting.push(p);
        }
        let (mut departed, mut halting) = (0, 0);
        if !routes.waiting.is_empty() {
            routes.failed.clear();
            let waiting = std::mem::take(&mut routes.waiting);
            for p in waiting {
                let r = &routes.routes[p.route as usize];
                let Some(k) = self.depart_lane(&p, r) else {
                    routes.waiting.push(p);
                    continue;
                };
                let lane = r.lanes[k];
                let Some(path) = r.paths[k] else {
                    routes.waiting.push(p); // refused before the run (a lane change it needs)
                    continue;
                };
                if routes.failed.contains(&lane) {
                    routes.waiting.push(p);
                    continue;
                }
                match self.try_insert(&p, lane, path) {
                    Some(v) => {
                        if let Some(lc) = self.lane_changing.as_deref_mut() {
                            lc.entered(v.name, p.route, v.speed_mps);
                        }
                        departed += 1;
                        halting += u32::from(v.speed_mps < HALTING_SPEED_MPS);
                        let l = &mut self.lanes[lane];
                        l.halting += u32::from(v.speed_mps < HALTING_SPEED_MPS);
                        let list = &mut l.vehicles;
                        let mut at = list.len();
                        while at > 0 && list.as_slice()[at - 1].pos_m < v.pos_m {
                            at -= 1;
                        }
                        list.insert(at, v);
                    }
                    None => {
                        routes.failed.push(lane);
                        routes.waiting.push(p);
                    }
                }
            }
        }
        self.routes = Some(routes);
        (departed, halting)
    }

    /// The type of a pending vehicle.
    fn pending_type(&self, p: &RoutePending) -> &TypeData {
        &self.types[p.vt as usize]
    }

    /// The lane (an index into the route's first-edge lanes) `departLane` picks now.
    fn depart_lane(&self, p: &RoutePending, r: &RouteLanes) -> Option<usize> {
        let ty = self.pending_type(p);
        let allowed = p.allowed;
        let pos_bound = match p.pos {
            DepartPos::At(x) if x >= 0.0 => x,
            DepartPos::At(x) => x + self.lanes[r.lanes[0]].length_m,
            _ => 0.0,
        };
        match p.lane {
            DepartLane::Index(i) => (i < 64 && allowed & (1 << i) != 0).then_some(i),
            DepartLane::First | DepartLane::Random => {
                (allowed != 0).then(|| allowed.trailing_zeros() as usize)
            }
            DepartLane::Free => self.free_lane(r, allowed, pos_bound),
            DepartLane::Allowed => {
                let next = if r.continues {
                    allowed & r.leading
                } else {
                    allowed
                };
                self.free_lane(r, next, pos_bound)
            }
            DepartLane::Best | DepartLane::BestProb => {
                // the lanes with the longest continuation: those that lead on (all of them for a
                // one-edge route, or when none does)
                let leading = allowed & r.leading;
                let best = if leading == 0 { allowed } else { leading };
                if p.lane == DepartLane::Best {
                    self.free_lane(r, best, pos_bound)
                } else {
                    let own_max = |k: usize| {
                        (self.lanes[r.lanes[k]].speed_mps * p.speed_factor)
                            .min2(ty.params.max_speed_mps)
                    };
                    self.probable_lane(r, best, pos_bound, own_max)
                }
            }
        }
    }

    /// Brutto occupancy of a lane: (length + minGap) of its vehicles over its length.
    fn occupancy(&self, lane: LaneId) -> f64 {
        let l = &self.lanes[lane];
        let sum: f64 = l
            .vehicles
            .as_slice()
            .iter()
            .map(|v| {
                let t = &self.types[v.vt as usize].params;
                t.length_m + t.min_gap_m
            })
            .sum();
        sum / l.length_m
    }

    /// The room before the last vehicle of lane `k` past `pos_bound` (the lane's length when it
    /// is empty).
    fn last_gap(&self, r: &RouteLanes, k: usize, pos_bound: f64) -> f64 {
        let l = &self.lanes[r.lanes[k]];
        l.vehicles.back().map_or(l.length_m, |v| v.pos_m) - pos_bound
    }

    /// `MSEdge::getFreeLane`: the lane with the most room, else the least occupied.
    fn free_lane(&self, r: &RouteLanes, cands: u64, pos_bound: f64) -> Option<usize> {
        let (mut res, mut least) = (None, f64::MAX);
        let (mut by_gap, mut largest_gap) = (None, 0.0);
        for k in lanes_of(cands) {
            let occ = self.occupancy(r.lanes[k]);
            if occ < least {
                (res, least) = (Some(k), occ);
            }
            let gap = self.last_gap(r, k, pos_bound);
            if gap > largest_gap {
                (by_gap, largest_gap) = (Some(k), gap);
            }
        }
        by_gap.or(res)
    }

    /// `MSEdge::getProbableLane`: as `free_lane`, but never left of a last vehicle faster than
    /// the ego could drive.
    fn probable_lane(
        &self,
        r: &RouteLanes,
        cands: u64,
        pos_bound: f64,
        own_max: impl Fn(usize) -> f64,
    ) -> Option<usize> {
        let (mut res, mut least) = (None, f64::MAX);
        let (mut by_gap, mut largest_gap, mut largest_speed) = (None, 0.0, 0.0);
        for k in lanes_of(cands) {
            let occ = self.occupancy(r.lanes[k]);
            if occ < least {
                (res, least) = (Some(k), occ);
            }
            let gap = self.last_gap(r, k, pos_bound);
            if gap > largest_gap && own_max(k) >= largest_speed {
                (by_gap, largest_gap) = (Some(k), gap);
            }
            if let Some(last) = self.lanes[r.lanes[k]].vehicles.back() {
                largest_speed = largest_speed.max2(last.limit_mps);
            }
        }
        by_gap.or(res)
    }

    /// The vehicle `p` would be on `lane` now, if its insertion is safe.
    fn try_insert(&mut self, p: &RoutePending, lane: LaneId, path: u32) -> Option<Vehicle> {
        let t = self.pending_type(p).params;
        let l = &self.lanes[lane];
        let len = l.length_m;
        let limit = (l.speed_mps * p.speed_factor).min2(t.max_speed_mps);
        let vehicles = l.vehicles.as_slice();
        let (mut speed, patch) = match p.speed {
            DepartSpeed::At(v) => (v, false),
            DepartSpeed::Random => (
                (self.rng_speed.random::<f64>() * limit * 10_000.0).round() / 10_000.0,
                true,
            ),
            DepartSpeed::Max => (limit, true),
            DepartSpeed::Desired => (limit, false),
            DepartSpeed::SpeedLimit => (l.speed_mps.min2(t.max_speed_mps), false),
            DepartSpeed::Last => match vehicles.last() {
                None => (limit, true),
                Some(last) => (limit.min2(last.speed_mps), false),
            },
            DepartSpeed::Avg => {
                if vehicles.is_empty() {
                    (limit.min2(l.speed_mps), true)
                } else {
                    let mean =
                        vehicles.iter().map(|v| v.speed_mps).sum::<f64>() / vehicles.len() as f64;
                    (limit.min2(mean), false)
                }
            }
        };
        let pos = match p.pos {
            // (free, random_free and stop are refused before the run)
            DepartPos::Base
            | DepartPos::Free
            | DepartPos::Random
            | DepartPos::RandomFree
            | DepartPos::Stop => (t.length_m + POSITION_EPS).min2(len),
            DepartPos::At(x) => {
                let x = if x < 0.0 { x + len } else { x };
                if (0.0..=len).contains(&x) { x } else { len }
            }
            DepartPos::Last => match vehicles.last() {
                None => len - POSITION_EPS,
                Some(last) => {
                    let last_t = &self.types[last.vt as usize].params;
                    let back = last.pos_m - last_t.length_m;
                    let secure = (brake_gap(speed, t.decel_mps2, t.tau_s)
                        - brake_gap(
                            last.speed_mps,
                            t.decel_mps2.max2(last_t.apparent_decel_mps2),
                            0.0,
                        ))
                    .max2(0.0);
                    (len - POSITION_EPS).min2(back - (secure + t.min_gap_m + POSITION_EPS))
                }
            },
        };
        if pos < t.length_m.min2(len) - 1e-9 && !matches!(p.pos, DepartPos::At(_)) {
            return None;
        }
        // adopt a safe speed, or fail
        let apply = |nspeed: f64, speed: &mut f64| -> bool {
            if nspeed < *speed {
                if patch {
                    *speed = nspeed.max2(0.0);
                } else {
                    return false;
                }
            }
            true
        };
        // a leader whose front lies `to_front` ahead: room for the ego, and a safe speed
        let behind = |leader: &Vehicle, to_front: f64, speed: &mut f64| -> bool {
            let lt = &self.types[leader.vt as usize].params;
            let gap = to_front - lt.length_m - t.min_gap_m;
            gap >= 0.0
                && apply(
                    t.insertion_follow_behind(gap, leader.speed_mps, lt.apparent_decel_mps2),
                    speed,
                )
        };
        // the leader ahead on the lane, and the follower behind
        let ahead = vehicles.iter().rposition(|v| v.pos_m >= pos);
        if let Some(i) = ahead {
            let leader = &vehicles[i];
            if !behind(leader, leader.pos_m - pos, &mut speed) {
                return None;
            }
        }
        if let Some(f) = vehicles.get(ahead.map_or(0, |i| i + 1)) {
            let ft = &self.types[f.vt as usize].params;
            let back_gap = pos - t.length_m - f.pos_m - ft.min_gap_m;
            let secure = (brake_gap(f.speed_mps, ft.decel_mps2, ft.tau_s)
                - brake_gap(speed, ft.decel_mps2.max2(t.apparent_decel_mps2), 0.0))
            .max2(0.0);
            if back_gap < secure {
                return None;
            }
        }
        // the lanes ahead along the path, as far as stopping from the speed could reach
        let lanes = &self.paths[path as usize].lanes;
        let signal = self.paths[path as usize].signal;
        let mut seen = len - pos;
        for i in 0..lanes.len() - 1 {
            if seen > brake_gap(speed, t.decel_mps2, t.tau_s) + t.min_gap_m + POSITION_EPS {
                break;
            }
            if let Some((at, link)) = signal
                && at == i
            {
                let must_stop = match self.signal[link] {
                    b'r' => true,
                    b'y' => seen >= brake_gap(speed, t.decel_mps2, 0.0),
                    _ => false,
                };
                if must_stop {
                    // SUMO's insertionStopSpeed: the safe stop speed with the vehicle's headway
                    let stop = v_stop(seen, t.decel_mps2, t.tau_s).min2(t.max_speed_mps);
                    if !apply(stop, &mut speed) {
                        return None;
                    }
                    break;
                }
            }
            let next = &self.lanes[lanes[i + 1]];
            if patch {
                let next_limit = (next.speed_mps * p.speed_factor).min2(t.max_speed_mps);
                if next_limit < speed {
                    speed = speed.min2(t.free_speed(seen, next_limit));
                }
            }
            if let Some(leader) = next.vehicles.back()
                && !behind(leader, seen + leader.pos_m, &mut speed)
            {
                return None;
            }
            seen += next.length_m;
        }
        let last_lane = lanes.len() == 1;
        let leave_at_m = if self.paths[path as usize].dead_end {
            NEVER_LEAVES_M
        } else {
            leave_at(len, last_lane)
        };
        let mut v = Vehicle {
            path,
            vt: p.vt,
            idx: 0,
            leave_at_m,
            pos_m: pos,
            speed_mps: speed,
            speed_factor: p.speed_factor,
            name: p.name,
            ..Vehicle::default()
        };
        v.limit_mps = self.vehicle_limit(lane, &v);
        Some(v)
    }
}
