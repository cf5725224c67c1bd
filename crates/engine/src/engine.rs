//! The engine: lanes, vehicles, one step = plan all → move all → insert.

use std::cell::Cell;
use std::collections::{HashMap, VecDeque};

use greentime_scenario::{ArrivalStream, Demand, LaneId, Scenario, mix_seed};
use greentime_simulator::{LaneReading, RunTotals, Sensors, SimError, Simulator, StepStats};
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};
use rand_pcg::Pcg64Mcg;

use crate::emissions::{STANDING_MG_PER_S, co2_fuel_mg_per_s};
use crate::junction::{Sibling, siblings};
use crate::krauss::{
    Bounds, EPS, HALTING_SPEED_MPS, Krauss, MinMax2, POSITION_EPS, SPEED_SNAP_MPS, VehicleType,
    brake_gap,
};

/// Engine settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EngineConfig {
    pub vtype: VehicleType,
    /// Seeds the run's independent streams: arrivals, speed factors, dawdling.
    pub seed: u64,
    /// The readings to keep: waiting times and the upstream detectors cost ~7% of a day's
    /// time, so a run whose controller reads neither leaves them out (the counts and the
    /// downstream occupancies are kept whatever is asked, as they cost nothing). Every
    /// reading by default.
    pub sensors: Sensors,
}

impl Default for EngineConfig {
    fn default() -> EngineConfig {
        EngineConfig {
            vtype: VehicleType::default(),
            seed: 0,
            sensors: Sensors::ALL,
        }
    }
}

/// A vehicle with a given departure time and lane path (for replays and tests).
#[derive(Debug, Clone, PartialEq)]
pub struct ExplicitDeparture {
    pub name: String,
    pub time_s: u32,
    /// Lanes driven: incoming, internal junction lanes, outgoing.
    pub path: Vec<LaneId>,
    /// `None` draws one from the vehicle type's distribution.
    pub speed_factor: Option<f64>,
}

/// Where vehicles come from.
#[derive(Debug, Clone)]
pub enum Departures {
    /// Poisson arrivals per flow at the demand's piecewise-constant rates.
    Poisson(Demand),
    /// A fixed list of vehicles.
    Explicit(Vec<ExplicitDeparture>),
}

/// Position and speed of one vehicle, as SUMO's `--fcd-output` reports them.
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleState {
    pub name: String,
    pub lane: LaneId,
    pub pos_m: f64,
    pub speed_mps: f64,
}

/// A lane path with the traffic-light link at its first junction.
#[derive(Debug, Clone)]
struct Path {
    lanes: Vec<LaneId>,
    /// (position in `lanes` of the lane before the link, link index).
    signal: Option<(usize, usize)>,
}

#[derive(Debug, Clone)]
struct Pending {
    path: u32,
    speed_factor: f64,
    name: u32,
}

#[derive(Debug, Clone, Default)]
struct LaneState {
    length_m: f64,
    speed_mps: f64,
    /// Vehicles whose front is on the lane, front first.
    vehicles: LaneQueue,
    /// Lanes that start at this lane's end (their last vehicles may still overhang it).
    successors: Vec<LaneId>,
    /// For an internal lane: the other internal lanes leaving the same incoming lane.
    siblings: Vec<Sibling>,
    /// Vehicles waiting to be inserted here, first come first served.
    backlog: VecDeque<Pending>,
    /// Vehicles whose front left this lane.
    crossed: u64,
    /// Halting vehicles on the lane after the last step (kept up to date as vehicles come and
    /// go, so that the readings need no second pass over the queue).
    halting: u32,
    /// Sum of the lane's vehicles' waiting times after the last step, s (whole seconds, so
    /// the running sum is exact whatever the order).
    waiting_sum_s: f64,
    /// Position of the lane's upstream detector (an induction loop), m from the lane's start.
    detector_m: Option<f64>,
    /// Whether a vehicle is over the detector after the last step.
    on_detector: bool,
    /// When the last vehicle's back left the detector, s (interpolated within the step).
    detector_left_s: f64,
}

#[derive(Debug, Clone, Default)]
struct Vehicle {
    path: u32,
    /// Position of the current lane in the path.
    idx: u32,
    pos_m: f64,
    speed_mps: f64,
    speed_factor: f64,
    /// The front position past which the vehicle leaves its lane (the lane's length), or
    /// arrives (on the route's last lane: length − POSITION_EPS).
    leave_at_m: f64,
    /// The vehicle's speed limit on its current lane (the lane's, times the speed factor,
    /// within the type's maximum).
    limit_mps: f64,
    /// When the vehicle entered the junction (its first internal lane), s.
    entered_junction_s: u32,
    waiting_s: f64,
    co2_mg: f64,
    fuel_mg: f64,
    name: u32,
    /// The safe upper bound on the next speed planned this step (a cell, so that the plan
    /// writes it while it reads the whole network).
    v_plan: Cell<f64>,
}

/// The vehicles on a lane, front first, as one contiguous slice: a vector with a moving head,
/// so that the front vehicle leaves in O(1) and the plan reads neighbours by plain indexing.
#[derive(Debug, Clone, Default)]
struct LaneQueue {
    buf: Vec<Vehicle>,
    head: usize,
}

impl LaneQueue {
    fn as_slice(&self) -> &[Vehicle] {
        &self.buf[self.head..]
    }
    fn as_mut_slice(&mut self) -> &mut [Vehicle] {
        &mut self.buf[self.head..]
    }
    fn len(&self) -> usize {
        self.buf.len() - self.head
    }
    fn is_empty(&self) -> bool {
        self.buf.len() == self.head
    }
    fn front(&self) -> Option<&Vehicle> {
        self.buf.get(self.head)
    }
    fn back(&self) -> Option<&Vehicle> {
        self.as_slice().last()
    }
    fn pop_front(&mut self) -> Option<Vehicle> {
        let v = self.buf.get(self.head)?.clone();
        self.head += 1;
        if self.head == self.buf.len() {
            self.buf.clear();
            self.head = 0;
        }
        Some(v)
    }
    fn push_back(&mut self, v: Vehicle) {
        if self.head >= 32 && self.head * 2 >= self.buf.len() {
            self.buf.drain(..self.head);
            self.head = 0;
        }
        self.buf.push(v);
    }
    /// Inserts at position `at` from the front.
    fn insert(&mut self, at: usize, v: Vehicle) {
        self.buf.insert(self.head + at, v);
    }
}

/// The native engine.
pub struct Engine {
    vtype: VehicleType,
    /// The cheap bounds of the plan, for the vehicle type.
    bounds: Bounds,
    lanes: Vec<LaneState>,
    paths: Vec<Path>,
    signal: Vec<u8>,
    time_s: u32,
    // departures
    flow_path: Vec<u32>,
    arrivals: Option<ArrivalStream>,
    /// Flows arriving this step (a reused buffer).
    arriving: Vec<usize>,
    explicit: VecDeque<(u32, Pending)>,
    names: Vec<String>,
    /// Lanes where vehicles enter the network.
    entry_lanes: Vec<LaneId>,
    /// Vehicles in all the lane backlogs (none, on most steps).
    backlogged: usize,
    /// Vehicles generated by the Poisson flows so far (their serial numbers).
    generated: u32,
    rng_speed: Pcg64Mcg,
    rng_dawdle: Pcg64Mcg,
    // detectors
    controlled: Vec<LaneId>,
    readings: Vec<LaneReading>,
    outgoing: Vec<LaneId>,
    outgoing_readings: Vec<LaneReading>,
    emissions: RunTotals,
    transfers: Vec<(Vehicle, LaneId)>,
    /// The readings kept (see [`EngineConfig::sensors`]).
    sensors: Sensors,
    /// Whether the CPU has x86-64-v3's features (see [`Engine::advance_fastest`]).
    x86_64_v3: bool,
}

/// Whether the CPU has the features of x86-64-v3 that [`Engine::advance_fastest`] uses.
fn has_x86_64_v3() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::is_x86_feature_detected as has;
        has!("avx")
            && has!("avx2")
            && has!("fma")
            && has!("bmi1")
            && has!("bmi2")
            && has!("lzcnt")
            && has!("movbe")
            && has!("f16c")
    }
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// See [`Vehicle::leave_at_m`].
#[inline]
fn leave_at(lane_length_m: f64, last_lane: bool) -> f64 {
    if last_lane {
        lane_length_m - POSITION_EPS
    } else {
        lane_length_m
    }
}

/// Where a vehicle `seen` metres before the stop line aims to stop: 1 m before it, less when it
/// cannot brake that early, never closer than POSITION_EPS (`planMoveInternal`).
#[inline]
fn stop_line_dist(seen: f64, brake_dist: f64) -> f64 {
    let offset = if seen >= brake_dist {
        (seen - brake_dist).min2(1.0)
    } else {
        1.0
    };
    (seen - offset.max2(POSITION_EPS)).max2(0.0)
}

/// What moving a lane's vehicles leaves in the lane's bookkeeping.
struct LaneMoved {
    halting: u32,
    waiting_s: f64,
    on_detector: bool,
    detector_left_s: f64,
}

/// Dawdles and moves a lane's vehicles by their planned bounds (the draws in queue order),
/// adds their emissions, and counts halting vehicles; with `WAITING` also their waiting times,
/// with `DETECTOR` the induction loop at `detector_m`.
#[inline(always)]
fn move_vehicles<const WAITING: bool, const DETECTOR: bool>(
    t: VehicleType,
    vehicles: &mut [Vehicle],
    rng_dawdle: &mut Pcg64Mcg,
    detector_m: f64,
    step_start_s: f64,
    detector_left_s: f64,
) -> LaneMoved {
    let wait_accel = 0.5 * t.accel_mps2;
    let mut out = LaneMoved {
        halting: 0,
        waiting_s: 0.0,
        on_detector: false,
        detector_left_s,
    };
    for veh in vehicles {
        let v_pos = veh.v_plan.get();
        let (v_next, (co2, fuel)) = if v_pos == 0.0 && veh.speed_mps == 0.0 {
            // stays standing whatever the dawdle draw (so none is drawn), idling
            (0.0, STANDING_MG_PER_S)
        } else {
            let r = if t.sigma > 0.0 {
                rng_dawdle.random::<f64>()
            } else {
                0.0
            };
            let v_next = t.finalize(veh.speed_mps, v_pos, r);
            (v_next, co2_fuel_mg_per_s(v_next, v_next - veh.speed_mps))
        };
        let accel = v_next - veh.speed_mps;
        veh.speed_mps = v_next;
        if DETECTOR {
            // an induction loop: occupied while front >= at >= back; the back's crossing time
            // is interpolated at the step's constant speed
            let at_m = detector_m;
            let (back_old, back_new) = (veh.pos_m - t.length_m, veh.pos_m + v_next - t.length_m);
            if veh.pos_m + v_next >= at_m && back_new <= at_m {
                out.on_detector = true;
            } else if back_old <= at_m && back_new > at_m {
                out.detector_left_s = out
                    .detector_left_s
                    .max(step_start_s + (at_m - back_old) / v_next);
            }
        }
        veh.pos_m += v_next;
        veh.co2_mg += co2;
        veh.fuel_mg += fuel;
        if WAITING {
            veh.waiting_s = if v_next <= HALTING_SPEED_MPS && accel <= wait_accel {
                veh.waiting_s + 1.0
            } else {
                0.0
            };
            out.waiting_s += veh.waiting_s;
        }
        out.halting += u32::from(v_next < HALTING_SPEED_MPS);
    }
    out
}

impl Engine {
    /// Builds an engine for `scenario` with the given departures.
    pub fn new(scenario: &Scenario, departures: Departures, config: EngineConfig) -> Engine {
        let net = &scenario.net;
        let mut lanes: Vec<LaneState> = net
            .lanes
            .iter()
            .map(|l| LaneState {
                length_m: l.length_m,
                speed_mps: l.speed_mps,
                ..LaneState::default()
            })
            .collect();
        for (lane, sibs) in lanes.iter_mut().zip(siblings(net)) {
            lane.siblings = sibs;
        }
        for (&lane, &pos_m) in scenario
            .controlled_lanes
            .iter()
            .zip(&scenario.detector_pos_m)
        {
            lanes[lane].detector_m = Some(pos_m);
            // SUMO 1.28 starts its induction loops with a last leave at −3600 s, so that they
            // read no recent vehicle at the start (MSInductLoop)
            lanes[lane].detector_left_s = -3600.0;
        }
        for c in &net.connections {
            let next = c.via.unwrap_or(c.to);
            if !lanes[c.from].successors.contains(&next) {
                lanes[c.from].successors.push(next);
            }
        }
        let n_links = net
            .traffic_lights
            .iter()
            .find(|(id, _)| *id == scenario.traffic_light)
            .map_or(0, |(_, n)| *n);

        let mut engine = Engine {
            vtype: config.vtype,
            bounds: Bounds::new(config.vtype.decel_mps2, config.vtype.tau_s),
            lanes,
            paths: Vec::new(),
            signal: vec![b'r'; n_links],
            time_s: 0,
            flow_path: Vec::new(),
            arrivals: None,
            arriving: Vec::new(),
            explicit: VecDeque::new(),
            names: Vec::new(),
            generated: 0,
            entry_lanes: Vec::new(),
            backlogged: 0,
            rng_speed: Pcg64Mcg::seed_from_u64(mix_seed(config.seed, 2)),
            rng_dawdle: Pcg64Mcg::seed_from_u64(mix_seed(config.seed, 3)),
            controlled: scenario.controlled_lanes.clone(),
            readings: vec![
                LaneReading {
                    waiting_s: if config.sensors.waiting {
                        0.0
                    } else {
                        f64::NAN
                    },
                    since_detection_s: if config.sensors.detectors {
                        0.0
                    } else {
                        f64::NAN
                    },
                    ..LaneReading::default()
                };
                scenario.controlled_lanes.len()
            ],
            outgoing: scenario.outgoing_lanes.clone(),
            outgoing_readings: vec![LaneReading::default(); scenario.outgoing_lanes.len()],
            emissions: RunTotals::default(),
            transfers: Vec::new(),
            sensors: Sensors {
                counts: true,
                outgoing: true,
                ..config.sensors
            },
            x86_64_v3: has_x86_64_v3(),
        };
        let mut path_ids: HashMap<Vec<LaneId>, u32> = HashMap::new();
        let mut path_id = |engine: &mut Engine, lanes: &[LaneId]| -> u32 {
            *path_ids.entry(lanes.to_vec()).or_insert_with(|| {
                let signal = net
                    .connections
                    .iter()
                    .find(|c| c.from == lanes[0] && c.via.unwrap_or(c.to) == lanes[1])
                    .and_then(|c| c.tl.as_ref())
                    .filter(|(tl, _)| *tl == scenario.traffic_light)
                    .map(|(_, ix)| (0, *ix));
                engine.paths.push(Path {
                    lanes: lanes.to_vec(),
                    signal,
                });
                (engine.paths.len() - 1) as u32
            })
        };
        match departures {
            Departures::Poisson(demand) => {
                engine.flow_path = demand
                    .flows
                    .iter()
                    .map(|f| path_id(&mut engine, &f.path))
                    .collect();
                engine.arrivals = Some(ArrivalStream::new(demand, config.seed));
            }
            Departures::Explicit(mut list) => {
                list.sort_by_key(|d| d.time_s);
                for d in list {
                    let path = path_id(&mut engine, &d.path);
                    let speed_factor = d.speed_factor.unwrap_or_else(|| engine.draw_speed_factor());
                    engine.names.push(d.name);
                    let name = (engine.names.len() - 1) as u32;
                    engine.explicit.push_back((
                        d.time_s,
                        Pending {
                            path,
                            speed_factor,
                            name,
                        },
                    ));
                }
            }
        }
        engine.entry_lanes = engine.paths.iter().map(|p| p.lanes[0]).collect();
        engine.entry_lanes.sort_unstable();
        engine.entry_lanes.dedup();
        engine
    }

    /// Speed factor ~ N(1, dev) truncated to [0.2, 2] by redrawing, rounded to 4 decimals (SUMO).
    fn draw_speed_factor(&mut self) -> f64 {
        let dev = self.vtype.speed_dev;
        if dev <= 0.0 {
            return 1.0;
        }
        let normal = Normal::new(1.0, dev).expect("finite deviation");
        loop {
            let x: f64 = normal.sample(&mut self.rng_speed);
            if (0.2..=2.0).contains(&x) {
                return (x * 10_000.0).round() / 10_000.0;
            }
        }
    }

    /// Queues this step's arrivals into the lane backlogs.
    fn generate(&mut self, t: u32) {
        if let Some(stream) = &mut self.arrivals {
            self.arriving.clear();
            stream.arrivals_at(t, &mut self.arriving);
            for i in 0..self.arriving.len() {
                let path = self.flow_path[self.arriving[i]];
                self.generated += 1;
                let speed_factor = self.draw_speed_factor();
                let lane = self.paths[path as usize].lanes[0];
                let name = self.generated;
                self.backlogged += 1;
                self.lanes[lane].backlog.push_back(Pending {
                    path,
                    speed_factor,
                    name,
                });
            }
        }
        while self.explicit.front().is_some_and(|(time, _)| *time <= t) {
            let (_, p) = self.explicit.pop_front().expect("checked");
            let lane = self.paths[p.path as usize].lanes[0];
            self.backlogged += 1;
            self.lanes[lane].backlog.push_back(p);
        }
    }

    #[inline]
    fn lane_limit(&self, lane: LaneId, speed_factor: f64) -> f64 {
        (self.lanes[lane].speed_mps * speed_factor).min2(self.vtype.max_speed_mps)
    }

    /// Vehicles on a sibling internal lane that have not yet diverged from the ego's internal lane
    /// `path.lanes[i]` are leaders (SUMO's same-source link leaders, `MSLink::getLeaderInfo`).
    /// `seen` is the distance from the ego's front to the end of that lane; `entry_seen` the
    /// distance to the stop line and the brake distance when the ego is still before it.
    fn adapt_to_siblings(
        &self,
        me: &Vehicle,
        path: &Path,
        i: usize,
        seen: f64,
        mut v_pos: f64,
        entry_seen: Option<(f64, f64)>,
    ) -> f64 {
        let t = &self.vtype;
        let v = me.speed_mps;
        let own = path.lanes[i];
        let own_len = self.lanes[own].length_m;
        let on_own = i == me.idx as usize;
        let bound = v_pos;
        for sib in &self.lanes[own].siblings {
            let to_divergence = seen - sib.behind_divergence_m;
            if to_divergence < 0.0 {
                continue; // the ego has passed the point where the lanes separate
            }
            let s_len = self.lanes[sib.lane].length_m;
            // foes with their front on the sibling lane, and foes on its successor whose back is
            // still on it; `back` is measured on the sibling lane
            let on_sibling = self.lanes[sib.lane]
                .vehicles
                .as_slice()
                .iter()
                .map(|x| (x, x.pos_m - t.length_m, true));
            let beyond = self.lanes[sib.lane].successors.iter().flat_map(|&o| {
                self.lanes[o]
                    .vehicles
                    .as_slice()
                    .iter()
                    .rev()
                    .take_while(|x| x.pos_m < t.length_m)
                    .filter(move |x| {
                        let p = &self.paths[x.path as usize];
                        x.idx > 0 && p.lanes[x.idx as usize - 1] == sib.lane
                    })
            });
            let beyond = beyond.map(|x| (x, s_len + x.pos_m - t.length_m, false));
            for (foe, back, foe_on_junction) in on_sibling.chain(beyond) {
                let behind_divergence = sib.foe_diverged_at_m - back;
                if behind_divergence < 0.0 {
                    continue; // the foe's back has left the shared part
                }
                if on_own {
                    if back + t.length_m < me.pos_m - t.length_m {
                        continue; // the foe is behind the ego
                    }
                    let in_the_way = to_divergence > 0.0 && behind_divergence < t.length_m;
                    let leads = !foe_on_junction
                        || match me.entered_junction_s.cmp(&foe.entered_junction_s) {
                            std::cmp::Ordering::Greater => true,
                            std::cmp::Ordering::Less => false,
                            std::cmp::Ordering::Equal if me.speed_mps != foe.speed_mps => {
                                me.speed_mps < foe.speed_mps
                            }
                            std::cmp::Ordering::Equal => me.name < foe.name,
                        };
                    if !(leads || in_the_way) {
                        continue;
                    }
                }
                let gap = to_divergence - t.min_gap_m - behind_divergence;
                let safe = if gap >= 0.0 {
                    t.follow_speed(gap, v, foe.speed_mps)
                } else {
                    t.stop_speed(seen - own_len - POSITION_EPS, v)
                };
                v_pos = v_pos.min2(safe);
            }
        }
        // before the stop line, a leader beyond it never forces harder braking than stopping at
        // the line would (SUMO raises the speed to the entry link's wait speed)
        if v_pos < bound
            && let Some((entry, brake_dist)) = entry_seen
        {
            let wait = t
                .stop_speed(stop_line_dist(entry, brake_dist), v)
                .min2(bound);
            v_pos = v_pos.max2(wait);
        }
        v_pos
    }

    /// The safe upper bound on the next speed of `me` on the lane `here`, behind `leader` on the
    /// same lane (`None` for the lane's front vehicle).
    #[inline(always)]
    fn plan(&self, here: &LaneState, me: &Vehicle, leader: Option<&Vehicle>) -> f64 {
        let t = &self.vtype;
        let v = me.speed_mps;
        if let Some(leader) = leader
            && v == 0.0
        {
            let gap = leader.pos_m - t.length_m - me.pos_m - t.min_gap_m;
            if leader.speed_mps == 0.0 && gap < EPS + SPEED_SNAP_MPS {
                // standing closed up behind a standing leader: v_stop(gap) < the snap speed, and
                // every other bound can only be lower, so the vehicle stays put (the most common
                // vehicle-step of a congested day, hence tested before anything else)
                return 0.0;
            }
        }
        let max_v = t.max_next_speed(v);
        let v_min_comfort = (v - t.decel_mps2).max2(0.0);
        let b = t.decel_mps2;
        let bounds = &self.bounds;
        // whether a leader at `gap` driving `v_leader` can lower the bound `bound`: a cheap test
        // that skips the square root and divisions of the exact rule when it cannot
        let binds = |gap: f64, v_leader: f64, bound: f64| {
            (gap < 0.0) | (gap + bounds.brake_gap_lower(v_leader) < bounds.stop_gap(bound))
        };
        let mut v_pos = max_v.min2(me.limit_mps.max2(v_min_comfort));

        let mut seen = here.length_m - me.pos_m;
        if let Some(leader) = leader {
            let gap = leader.pos_m - t.length_m - me.pos_m - t.min_gap_m;
            if binds(gap, leader.speed_mps, v_pos) {
                v_pos = v_pos.min2(t.follow_speed(gap, v, leader.speed_mps));
            }
        } else {
            // vehicles that have left this lane but still overhang it (partial occupation)
            for &s in &here.successors {
                if let Some(leader) = self.lanes[s].vehicles.back()
                    && leader.pos_m < t.length_m
                {
                    let gap = seen + leader.pos_m - t.length_m - t.min_gap_m;
                    if binds(gap, leader.speed_mps, v_pos) {
                        v_pos = v_pos.min2(t.follow_speed(gap, v, leader.speed_mps));
                    }
                }
            }
        }

        if here.successors.is_empty() {
            return v_pos; // a lane that leads nowhere is the last of every route on it
        }
        // beyond `far` nothing can bind below max_v (see the krauss tests)
        let far = max_v + bounds.brake_gap_upper(max_v) + 1.0;
        if seen >= far && here.siblings.is_empty() {
            return v_pos; // far from the lane's end (most vehicles on an approach)
        }
        let path = &self.paths[me.path as usize];
        if !here.siblings.is_empty() {
            v_pos = self.adapt_to_siblings(me, path, me.idx as usize, seen, v_pos, None);
        }
        let mut i = me.idx as usize;
        if i + 1 == path.lanes.len() {
            return v_pos; // on the last lane: nothing lies ahead but the route's end
        }
        // distance to the stop line when the signal link ahead was passed open (for the floor below)
        let mut entry_seen = None;
        // nothing beyond `far` can bind (see the krauss tests), so the look-ahead stops there
        while i + 1 < path.lanes.len() && seen < far {
            if let Some((at, link)) = path.signal
                && at == i
            {
                let brake_dist = brake_gap(v, b, 0.0);
                let must_stop = match self.signal[link] {
                    b'r' => true,
                    b'y' => seen >= brake_dist,
                    _ => false,
                };
                if must_stop {
                    let stop_dist = stop_line_dist(seen, brake_dist);
                    if stop_dist < bounds.stop_gap_1s(v_pos) {
                        v_pos = v_pos.min2(t.stop_speed(stop_dist, v));
                    }
                    break;
                }
                entry_seen = Some((seen, brake_dist));
            }
            i += 1;
            let next = path.lanes[i];
            let limit = self.lane_limit(next, me.speed_factor);
            if limit < v_pos {
                // SUMO 1.28 floors this at v − b − NUMERICAL_EPS ("speed limits are not emergencies")
                v_pos = v_pos.min2(t.free_speed(seen, limit).max2(v_min_comfort - EPS));
            }
            let nl = &self.lanes[next];
            if let Some(leader) = nl.vehicles.back() {
                let gap = seen + leader.pos_m - t.length_m - t.min_gap_m;
                if binds(gap, leader.speed_mps, v_pos) {
                    v_pos = v_pos.min2(t.follow_speed(gap, v, leader.speed_mps));
                }
            }
            seen += nl.length_m;
            if !nl.siblings.is_empty() {
                v_pos = self.adapt_to_siblings(me, path, i, seen, v_pos, entry_seen);
            }
        }
        v_pos
    }

    /// Inserts at most one backlogged vehicle per lane; returns (departed, of them halting).
    fn insert(&mut self) -> (u32, u32) {
        let t = self.vtype;
        let (mut departed, mut halting) = (0, 0);
        if self.backlogged == 0 {
            return (departed, halting);
        }
        let depart_pos = t.length_m + POSITION_EPS;
        for &lane in &self.entry_lanes {
            let Some(p) = self.lanes[lane].backlog.front() else {
                continue;
            };
            let limit_mps = self.lane_limit(lane, p.speed_factor);
            let mut speed = limit_mps;
            if let Some(leader) = self.lanes[lane].vehicles.back() {
                let gap = leader.pos_m - t.length_m - depart_pos - t.min_gap_m;
                if gap < 0.0 {
                    continue;
                }
                speed = speed.min2(t.insertion_follow(gap, leader.speed_mps));
            }
            let p = self.lanes[lane].backlog.pop_front().expect("checked");
            self.backlogged -= 1;
            let last_lane = self.paths[p.path as usize].lanes.len() == 1;
            let l = &mut self.lanes[lane];
            let leave_at_m = leave_at(l.length_m, last_lane);
            l.halting += u32::from(speed < HALTING_SPEED_MPS);
            l.vehicles.push_back(Vehicle {
                path: p.path,
                idx: 0,
                leave_at_m,
                pos_m: depart_pos,
                speed_mps: speed,
                speed_factor: p.speed_factor,
                limit_mps,
                name: p.name,
                ..Vehicle::default()
            });
            departed += 1;
            if speed < HALTING_SPEED_MPS {
                halting += 1;
            }
        }
        (departed, halting)
    }

    /// One step: plan every vehicle from the previous state, move every vehicle, hand vehicles
    /// on to the next lane or let them arrive, then insert.
    #[inline(always)]
    fn advance(&mut self) -> StepStats {
        let t = self.vtype;
        // plan (Jacobi): every vehicle from the previous step's state
        for here in &self.lanes {
            let vehicles = here.vehicles.as_slice();
            let mut leader = None;
            for me in vehicles {
                me.v_plan.set(self.plan(here, me, leader));
                leader = Some(me);
            }
        }
        // move: dawdle (draws in lane order), then advance
        let mut halting = 0u32;
        let mut arrived = 0u32;
        let step_start_s = f64::from(self.time_s);
        let (waiting, detectors) = (self.sensors.waiting, self.sensors.detectors);
        for lane in 0..self.lanes.len() {
            let l = &mut self.lanes[lane];
            l.on_detector = false;
            if l.vehicles.is_empty() {
                continue; // most lanes are empty most of the time
            }
            let vehicles = l.vehicles.as_mut_slice();
            let (rng, left_s) = (&mut self.rng_dawdle, l.detector_left_s);
            // the readings asked for are fixed for the run: one loop for each combination
            // keeps their tests out of the loop
            let moved = match (waiting, l.detector_m.filter(|_| detectors)) {
                (true, Some(at_m)) => {
                    move_vehicles::<true, true>(t, vehicles, rng, at_m, step_start_s, left_s)
                }
                (true, None) => {
                    move_vehicles::<true, false>(t, vehicles, rng, 0.0, step_start_s, left_s)
                }
                (false, Some(at_m)) => {
                    move_vehicles::<false, true>(t, vehicles, rng, at_m, step_start_s, left_s)
                }
                (false, None) => {
                    move_vehicles::<false, false>(t, vehicles, rng, 0.0, step_start_s, left_s)
                }
            };
            halting += moved.halting;
            l.on_detector = moved.on_detector;
            l.detector_left_s = moved.detector_left_s;
            l.halting = moved.halting;
            l.waiting_sum_s = moved.waiting_s;
            // hand over vehicles whose front passed the lane end (front first, order is kept)
            while self.lanes[lane]
                .vehicles
                .front()
                .is_some_and(|v| v.pos_m > v.leave_at_m)
            {
                let l = &mut self.lanes[lane];
                let mut veh = l.vehicles.pop_front().expect("checked");
                let veh_halting = veh.speed_mps < HALTING_SPEED_MPS;
                l.halting -= u32::from(veh_halting);
                l.waiting_sum_s -= veh.waiting_s;
                let path = &self.paths[veh.path as usize];
                let last = path.lanes.len() - 1;
                let mut idx = veh.idx as usize;
                if idx < last {
                    self.lanes[lane].crossed += 1;
                }
                while idx < last && veh.pos_m > self.lanes[path.lanes[idx]].length_m {
                    veh.pos_m -= self.lanes[path.lanes[idx]].length_m;
                    idx += 1;
                }
                if veh.idx == 0 && idx > 0 {
                    veh.entered_junction_s = self.time_s;
                }
                veh.idx = idx as u32;
                veh.leave_at_m = leave_at(self.lanes[path.lanes[idx]].length_m, idx == last);
                veh.limit_mps = self.lane_limit(path.lanes[idx], veh.speed_factor);
                if veh.pos_m > veh.leave_at_m {
                    // arrived: the front passed the end of the route (SUMO: pos > length − POSITION_EPS)
                    arrived += 1;
                    halting -= u32::from(veh_halting);
                    self.emissions.arrived += 1;
                    self.emissions.co2_mg += veh.co2_mg;
                    self.emissions.fuel_mg += veh.fuel_mg;
                } else {
                    self.transfers.push((veh, path.lanes[idx]));
                }
            }
        }
        let mut transfers = std::mem::take(&mut self.transfers);
        for (veh, lane) in transfers.drain(..) {
            let l = &mut self.lanes[lane];
            l.halting += u32::from(veh.speed_mps < HALTING_SPEED_MPS);
            l.waiting_sum_s += veh.waiting_s;
            let list = &mut l.vehicles;
            let mut at = list.len();
            while at > 0 && list.as_slice()[at - 1].pos_m < veh.pos_m {
                at -= 1;
            }
            list.insert(at, veh);
        }
        self.transfers = transfers;
        self.generate(self.time_s);
        let (departed, inserted_halting) = self.insert();
        halting += inserted_halting;
        for (r, &lane) in self.readings.iter_mut().zip(&self.controlled) {
            let l = &self.lanes[lane];
            // (the readings not asked for stay NaN from the start)
            r.halting = l.halting;
            r.crossed = l.crossed;
            r.vehicles = l.vehicles.len() as u32;
            if waiting {
                r.waiting_s = l.waiting_sum_s;
            }
            if detectors {
                r.since_detection_s = if l.on_detector {
                    0.0
                } else {
                    f64::from(self.time_s + 1) - l.detector_left_s
                };
            }
        }
        for (r, &lane) in self.outgoing_readings.iter_mut().zip(&self.outgoing) {
            r.vehicles = self.lanes[lane].vehicles.len() as u32;
        }
        self.time_s += 1;
        StepStats {
            halting,
            departed,
            arrived,
        }
    }

    /// [`Engine::advance`] compiled for x86-64-v3 (AVX2, FMA, BMI) when the CPU has it, which
    /// takes 12% fewer instructions (three-operand forms; Rust never fuses a multiply and an add
    /// on its own, so the results are the same bits either way), and as built otherwise.
    fn advance_fastest(&mut self) -> StepStats {
        #[cfg(target_arch = "x86_64")]
        {
            /// # Safety
            /// The CPU must have every feature enabled here.
            #[target_feature(enable = "avx,avx2,fma,bmi1,bmi2,lzcnt,movbe,f16c")]
            unsafe fn advance_v3(engine: &mut Engine) -> StepStats {
                engine.advance()
            }
            if self.x86_64_v3 {
                // SAFETY: Engine::new checked that the CPU has these features.
                return unsafe { advance_v3(self) };
            }
        }
        self.advance()
    }

    /// Whether steps run the code compiled for x86-64-v3 (see [`Engine::advance_fastest`]).
    pub fn uses_x86_64_v3(&self) -> bool {
        self.x86_64_v3
    }

    /// Runs the steps on the code as built, whatever the CPU has (for comparing the two).
    pub fn use_portable_code(&mut self) {
        self.x86_64_v3 = false;
    }

    /// Every vehicle in the network with its lane, front position and speed.
    pub fn vehicle_states(&self) -> Vec<VehicleState> {
        let mut out = Vec::new();
        for (lane, l) in self.lanes.iter().enumerate() {
            for v in l.vehicles.as_slice() {
                out.push(VehicleState {
                    name: self
                        .names
                        .get(v.name as usize)
                        .cloned()
                        .unwrap_or_else(|| format!("veh{}", v.name)),
                    lane,
                    pos_m: v.pos_m,
                    speed_mps: v.speed_mps,
                });
            }
        }
        out
    }

    /// Vehicles in the network now.
    pub fn vehicle_count(&self) -> usize {
        self.lanes.iter().map(|l| l.vehicles.len()).sum()
    }

    /// Vehicles waiting in the insertion backlogs now.
    pub fn backlog_count(&self) -> usize {
        self.lanes.iter().map(|l| l.backlog.len()).sum()
    }
}

impl Simulator for Engine {
    fn lane_ids(&self) -> Vec<String> {
        self.controlled
            .iter()
            .map(|l| format!("lane#{l}"))
            .collect()
    }

    fn set_signal(&mut self, state: &str) -> Result<(), SimError> {
        if state.len() != self.signal.len() || !state.bytes().all(|c| b"Ggyr".contains(&c)) {
            return Err(SimError(format!(
                "signal state \"{state}\" must have {} characters from G, g, y, r",
                self.signal.len()
            )));
        }
        self.signal.copy_from_slice(state.as_bytes());
        Ok(())
    }

    fn step(&mut self) -> Result<StepStats, SimError> {
        Ok(self.advance_fastest())
    }

    fn time_s(&self) -> u32 {
        self.time_s
    }

    fn readings(&self) -> &[LaneReading] {
        &self.readings
    }

    fn outgoing_readings(&self) -> &[LaneReading] {
        &self.outgoing_readings
    }

    fn sensors(&self) -> Sensors {
        self.sensors
    }

    fn finish(&mut self) -> Result<RunTotals, SimError> {
        Ok(self.emissions.clone())
    }
}
