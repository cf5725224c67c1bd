//! The engine: lanes, vehicles, one step = plan all → move all → insert.

use std::collections::{HashMap, VecDeque};

use greentime_scenario::{Demand, LaneId, Scenario};
use greentime_simulator::{EmissionTotals, LaneReading, SimError, Simulator, StepStats};
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Exp, Normal};
use rand_pcg::Pcg64Mcg;

use crate::emissions::co2_fuel_mg_per_s;
use crate::krauss::{EPS, HALTING_SPEED_MPS, Krauss, POSITION_EPS, VehicleType, brake_gap};

/// Engine settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EngineConfig {
    pub vtype: VehicleType,
    /// Seeds three independent streams: arrivals, speed factors, dawdling.
    pub seed: u64,
}

impl Default for EngineConfig {
    fn default() -> Self {
        EngineConfig {
            vtype: VehicleType::default(),
            seed: 0,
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
    internal: bool,
    /// Vehicles whose front is on the lane, front first.
    vehicles: VecDeque<u32>,
    /// Lanes that start at this lane's end (their last vehicles may still overhang it).
    successors: Vec<LaneId>,
    /// Vehicles waiting to be inserted here, first come first served.
    backlog: VecDeque<Pending>,
    /// Vehicles whose front left this lane.
    crossed: u64,
}

#[derive(Debug, Clone, Default)]
struct Vehicle {
    path: u32,
    /// Position of the current lane in the path.
    idx: u32,
    pos_m: f64,
    speed_mps: f64,
    speed_factor: f64,
    waiting_s: f64,
    co2_mg: f64,
    fuel_mg: f64,
    name: u32,
}

/// Poisson arrival state of one flow.
#[derive(Debug, Clone)]
struct FlowClock {
    interval: usize,
    next_s: f64,
}

/// The native engine.
pub struct Engine {
    vtype: VehicleType,
    lanes: Vec<LaneState>,
    paths: Vec<Path>,
    vehicles: Vec<Vehicle>,
    alive: Vec<bool>,
    free: Vec<u32>,
    next_speed: Vec<f64>,
    signal: Vec<u8>,
    time_s: u32,
    // departures
    demand: Option<Demand>,
    flow_path: Vec<u32>,
    clocks: Vec<FlowClock>,
    explicit: VecDeque<(u32, Pending)>,
    names: Vec<String>,
    rng_arrivals: Pcg64Mcg,
    rng_speed: Pcg64Mcg,
    rng_dawdle: Pcg64Mcg,
    // detectors
    controlled: Vec<LaneId>,
    readings: Vec<LaneReading>,
    emissions: EmissionTotals,
    transfers: Vec<(u32, LaneId)>,
}

/// SplitMix64 step: decorrelates the seeds of the three random streams.
fn mix(seed: u64, stream: u64) -> u64 {
    let mut z = seed
        .wrapping_add(stream.wrapping_mul(0x9E37_79B9_7F4A_7C15))
        .wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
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
                internal: l.internal,
                ..LaneState::default()
            })
            .collect();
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
            lanes,
            paths: Vec::new(),
            vehicles: Vec::new(),
            alive: Vec::new(),
            free: Vec::new(),
            next_speed: Vec::new(),
            signal: vec![b'r'; n_links],
            time_s: 0,
            demand: None,
            flow_path: Vec::new(),
            clocks: Vec::new(),
            explicit: VecDeque::new(),
            names: Vec::new(),
            rng_arrivals: Pcg64Mcg::seed_from_u64(mix(config.seed, 1)),
            rng_speed: Pcg64Mcg::seed_from_u64(mix(config.seed, 2)),
            rng_dawdle: Pcg64Mcg::seed_from_u64(mix(config.seed, 3)),
            controlled: scenario.controlled_lanes.clone(),
            readings: vec![LaneReading::default(); scenario.controlled_lanes.len()],
            emissions: EmissionTotals::default(),
            transfers: Vec::new(),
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
                engine.clocks = vec![
                    FlowClock {
                        interval: 0,
                        next_s: f64::NAN
                    };
                    demand.flows.len()
                ];
                for f in 0..demand.flows.len() {
                    engine.start_interval(&demand, f, 0);
                }
                engine.demand = Some(demand);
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

    /// Starts flow `f`'s clock at interval `iv` (memoryless, so a fresh draw per interval is exact).
    fn start_interval(&mut self, demand: &Demand, f: usize, iv: usize) {
        let mut iv = iv;
        while iv < demand.intervals.len() {
            let interval = &demand.intervals[iv];
            let rate = interval.rate_vps[f];
            if rate > 0.0 {
                let gap: f64 = Exp::new(rate)
                    .expect("positive rate")
                    .sample(&mut self.rng_arrivals);
                let t = f64::from(interval.start_s) + gap;
                if t < f64::from(interval.end_s) {
                    self.clocks[f] = FlowClock {
                        interval: iv,
                        next_s: t,
                    };
                    return;
                }
            }
            iv += 1;
        }
        self.clocks[f] = FlowClock {
            interval: iv,
            next_s: f64::INFINITY,
        };
    }

    /// Queues this step's arrivals into the lane backlogs.
    fn generate(&mut self, t: u32) {
        let now = f64::from(t);
        if let Some(demand) = self.demand.take() {
            for f in 0..self.clocks.len() {
                // an arrival at continuous time x departs at the first whole step >= x
                while self.clocks[f].next_s <= now {
                    let path = self.flow_path[f];
                    let speed_factor = self.draw_speed_factor();
                    let lane = self.paths[path as usize].lanes[0];
                    self.lanes[lane].backlog.push_back(Pending {
                        path,
                        speed_factor,
                        name: u32::MAX,
                    });
                    let FlowClock { interval, next_s } = self.clocks[f].clone();
                    let iv = &demand.intervals[interval];
                    let gap: f64 = Exp::new(iv.rate_vps[f])
                        .expect("positive rate")
                        .sample(&mut self.rng_arrivals);
                    if next_s + gap < f64::from(iv.end_s) {
                        self.clocks[f].next_s = next_s + gap;
                    } else {
                        self.start_interval(&demand, f, interval + 1);
                    }
                }
            }
            self.demand = Some(demand);
        }
        while self.explicit.front().is_some_and(|(time, _)| *time <= t) {
            let (_, p) = self.explicit.pop_front().expect("checked");
            let lane = self.paths[p.path as usize].lanes[0];
            self.lanes[lane].backlog.push_back(p);
        }
    }

    #[inline]
    fn lane_limit(&self, lane: LaneId, speed_factor: f64) -> f64 {
        (self.lanes[lane].speed_mps * speed_factor).min(self.vtype.max_speed_mps)
    }

    /// The safe upper bound on the next speed of vehicle `vid`, `k`-th from the front of `lane`.
    fn plan(&self, vid: u32, lane: LaneId, k: usize) -> f64 {
        let t = &self.vtype;
        let me = &self.vehicles[vid as usize];
        let v = me.speed_mps;
        let path = &self.paths[me.path as usize];
        let max_v = t.max_next_speed(v);
        let v_min_comfort = (v - t.decel_mps2).max(0.0);
        let dist = max_v + brake_gap(max_v, t.decel_mps2, t.tau_s);
        // beyond this gap no leader or stop can bind below max_v
        let far = dist + 1.0;
        let mut v_pos = max_v.min(self.lane_limit(lane, me.speed_factor).max(v_min_comfort));

        let here = &self.lanes[lane];
        let mut seen = here.length_m - me.pos_m;
        if k > 0 {
            let leader = &self.vehicles[here.vehicles[k - 1] as usize];
            let gap = leader.pos_m - t.length_m - me.pos_m - t.min_gap_m;
            if gap < far {
                v_pos = v_pos.min(t.follow_speed(gap, v, leader.speed_mps));
            }
        } else {
            // vehicles that have left this lane but still overhang it (partial occupation)
            for &s in &here.successors {
                if let Some(&lv) = self.lanes[s].vehicles.back() {
                    let leader = &self.vehicles[lv as usize];
                    if leader.pos_m < t.length_m {
                        let gap = seen + leader.pos_m - t.length_m - t.min_gap_m;
                        v_pos = v_pos.min(t.follow_speed(gap, v, leader.speed_mps));
                    }
                }
            }
        }

        let mut i = me.idx as usize;
        while i + 1 < path.lanes.len() {
            if let Some((at, link)) = path.signal
                && at == i
            {
                let state = self.signal[link];
                let must_stop = match state {
                    b'r' => true,
                    b'y' => seen >= brake_gap(v, t.decel_mps2, 0.0),
                    _ => false,
                };
                if must_stop {
                    if seen < far {
                        let brake_dist = brake_gap(v, t.decel_mps2, 0.0);
                        let offset = (seen - brake_dist).min(1.0).max(POSITION_EPS);
                        v_pos = v_pos.min(t.stop_speed((seen - offset).max(0.0), v));
                    }
                    break;
                }
            }
            i += 1;
            let next = path.lanes[i];
            let limit = self.lane_limit(next, me.speed_factor);
            if limit < v_pos {
                // SUMO 1.28 floors this at v − b − NUMERICAL_EPS ("speed limits are not emergencies")
                v_pos = v_pos.min(t.free_speed(seen, limit).max(v_min_comfort - EPS));
            }
            let nl = &self.lanes[next];
            if let Some(&lv) = nl.vehicles.back() {
                let leader = &self.vehicles[lv as usize];
                let gap = seen + leader.pos_m - t.length_m - t.min_gap_m;
                if gap < far {
                    v_pos = v_pos.min(t.follow_speed(gap, v, leader.speed_mps));
                }
            }
            seen += nl.length_m;
            if seen > dist && !nl.internal {
                break;
            }
        }
        v_pos
    }

    fn alloc(&mut self, v: Vehicle) -> u32 {
        match self.free.pop() {
            Some(id) => {
                self.vehicles[id as usize] = v;
                self.alive[id as usize] = true;
                id
            }
            None => {
                self.vehicles.push(v);
                self.alive.push(true);
                self.next_speed.push(0.0);
                (self.vehicles.len() - 1) as u32
            }
        }
    }

    /// Inserts at most one backlogged vehicle per lane; returns (departed, of them halting).
    fn insert(&mut self) -> (u32, u32) {
        let t = self.vtype;
        let (mut departed, mut halting) = (0, 0);
        let depart_pos = t.length_m + POSITION_EPS;
        for lane in 0..self.lanes.len() {
            let Some(p) = self.lanes[lane].backlog.front() else {
                continue;
            };
            let mut speed = self.lane_limit(lane, p.speed_factor);
            if let Some(&lv) = self.lanes[lane].vehicles.back() {
                let leader = &self.vehicles[lv as usize];
                let gap = leader.pos_m - t.length_m - depart_pos - t.min_gap_m;
                if gap < 0.0 {
                    continue;
                }
                speed = speed.min(t.insertion_follow(gap, leader.speed_mps));
            }
            let p = self.lanes[lane].backlog.pop_front().expect("checked");
            let vid = self.alloc(Vehicle {
                path: p.path,
                idx: 0,
                pos_m: depart_pos,
                speed_mps: speed,
                speed_factor: p.speed_factor,
                name: p.name,
                ..Vehicle::default()
            });
            self.lanes[lane].vehicles.push_back(vid);
            departed += 1;
            if speed < HALTING_SPEED_MPS {
                halting += 1;
            }
        }
        (departed, halting)
    }

    /// One step: plan every vehicle from the previous state, move every vehicle, hand vehicles
    /// on to the next lane or let them arrive, then insert.
    fn advance(&mut self) -> StepStats {
        let t = self.vtype;
        // plan (Jacobi): all from the previous step's state; dawdle draws in lane order
        for lane in 0..self.lanes.len() {
            for k in 0..self.lanes[lane].vehicles.len() {
                let vid = self.lanes[lane].vehicles[k];
                let v_pos = self.plan(vid, lane, k);
                let r = if t.sigma > 0.0 {
                    self.rng_dawdle.random::<f64>()
                } else {
                    0.0
                };
                self.next_speed[vid as usize] =
                    t.finalize(self.vehicles[vid as usize].speed_mps, v_pos, r);
            }
        }
        // move
        let mut halting = 0u32;
        let mut arrived = 0u32;
        let wait_accel = 0.5 * t.accel_mps2;
        for lane in 0..self.lanes.len() {
            let n = self.lanes[lane].vehicles.len();
            for k in 0..n {
                let vid = self.lanes[lane].vehicles[k] as usize;
                let v_next = self.next_speed[vid];
                let veh = &mut self.vehicles[vid];
                let accel = v_next - veh.speed_mps;
                veh.speed_mps = v_next;
                veh.pos_m += v_next;
                let (co2, fuel) = co2_fuel_mg_per_s(v_next, accel);
                veh.co2_mg += co2;
                veh.fuel_mg += fuel;
                if v_next <= HALTING_SPEED_MPS && accel <= wait_accel {
                    veh.waiting_s += 1.0;
                } else {
                    veh.waiting_s = 0.0;
                }
                if v_next < HALTING_SPEED_MPS {
                    halting += 1;
                }
            }
            // hand over vehicles whose front passed the lane end (front first, order is kept)
            while let Some(&vid) = self.lanes[lane].vehicles.front() {
                let veh = &mut self.vehicles[vid as usize];
                let path = &self.paths[veh.path as usize];
                let last = path.lanes.len() - 1;
                let mut idx = veh.idx as usize;
                let len = self.lanes[path.lanes[idx]].length_m;
                let arrives_here = idx == last && veh.pos_m > len - POSITION_EPS;
                if !arrives_here && veh.pos_m <= len {
                    break;
                }
                self.lanes[lane].vehicles.pop_front();
                if idx < last {
                    self.lanes[lane].crossed += 1;
                }
                while idx < last && veh.pos_m > self.lanes[path.lanes[idx]].length_m {
                    veh.pos_m -= self.lanes[path.lanes[idx]].length_m;
                    idx += 1;
                }
                veh.idx = idx as u32;
                if idx == last && veh.pos_m > self.lanes[path.lanes[idx]].length_m - POSITION_EPS {
                    arrived += 1;
                    if veh.speed_mps < HALTING_SPEED_MPS {
                        halting -= 1;
                    }
                    self.emissions.arrived += 1;
                    self.emissions.co2_mg += veh.co2_mg;
                    self.emissions.fuel_mg += veh.fuel_mg;
                    self.alive[vid as usize] = false;
                    self.free.push(vid);
                } else {
                    self.transfers.push((vid, path.lanes[idx]));
                }
            }
        }
        for (vid, lane) in std::mem::take(&mut self.transfers) {
            let pos = self.vehicles[vid as usize].pos_m;
            let list = &self.lanes[lane].vehicles;
            let mut at = list.len();
            while at > 0 && self.vehicles[list[at - 1] as usize].pos_m < pos {
                at -= 1;
            }
            self.lanes[lane].vehicles.insert(at, vid);
        }
        self.generate(self.time_s);
        let (departed, inserted_halting) = self.insert();
        halting += inserted_halting;
        for (r, &lane) in self.readings.iter_mut().zip(&self.controlled) {
            let l = &self.lanes[lane];
            let mut reading = LaneReading {
                crossed: l.crossed,
                vehicles: l.vehicles.len() as u32,
                ..LaneReading::default()
            };
            for &vid in &l.vehicles {
                let veh = &self.vehicles[vid as usize];
                reading.halting += u32::from(veh.speed_mps < HALTING_SPEED_MPS);
                reading.waiting_s += veh.waiting_s;
            }
            *r = reading;
        }
        self.time_s += 1;
        StepStats {
            halting,
            departed,
            arrived,
        }
    }

    /// Every vehicle in the network with its lane, front position and speed.
    pub fn vehicle_states(&self) -> Vec<VehicleState> {
        let mut out = Vec::new();
        for (lane, l) in self.lanes.iter().enumerate() {
            for &vid in &l.vehicles {
                let v = &self.vehicles[vid as usize];
                out.push(VehicleState {
                    name: self
                        .names
                        .get(v.name as usize)
                        .cloned()
                        .unwrap_or_else(|| format!("veh{vid}")),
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
        Ok(self.advance())
    }

    fn time_s(&self) -> u32 {
        self.time_s
    }

    fn readings(&self) -> &[LaneReading] {
        &self.readings
    }

    fn finish(&mut self) -> Result<EmissionTotals, SimError> {
        Ok(self.emissions)
    }
}
