//! The engine: its state, its construction and the outline of a step (plan all → move all →
//! insert → read); each phase lives in its own module ([`crate::plan`], [`crate::movement`],
//! [`crate::insertion`], [`crate::readings`]), on the data of [`crate::lane`] and
//! [`crate::vehicle`].

use std::collections::VecDeque;

use greentime_scenario::routes::Realisation;
use greentime_scenario::{ArrivalStream, Demand, LaneId, Scenario, mix_seed};
use greentime_simulator::{LaneReading, RunTotals, Sensors, SimError, Simulator, StepStats};
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

use crate::approach::{Approach, LinkItem};
use crate::departure::RouteDepartures;
use crate::dispatch::has_x86_64_v3;
use crate::emissions::Emitter;
use crate::krauss::{Bounds, MinMax2, VehicleType};
use crate::lane::{LaneState, build_lanes};
use crate::readings::initial_readings;
use crate::right_of_way::RightOfWay;
use crate::vehicle::{Path, Pending, Vehicle};

/// Engine settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EngineConfig {
    /// The type of every vehicle (a run has one).
    pub vtype: VehicleType,
    /// Seeds the run's independent streams: arrivals, speed factors, dawdling.
    pub seed: u64,
    /// The readings to keep: waiting times and the upstream detectors cost a measurable share
    /// of a day's time, so a run whose controller reads neither leaves them out (the counts and the
    /// downstream occupancies are kept whatever is asked, as they cost nothing). Every
    /// reading by default.
    pub sensors: Sensors,
    /// When the run begins, s (the first step's time; route files' departures are absolute).
    pub begin_s: u32,
}

impl Default for EngineConfig {
    fn default() -> EngineConfig {
        EngineConfig {
            vtype: VehicleType::default(),
            seed: 0,
            sensors: Sensors::ALL,
            begin_s: 0,
        }
    }
}

/// A vehicle with a given departure time and lane path (for replays and tests).
#[derive(Debug, Clone, PartialEq)]
pub struct ExplicitDeparture {
    /// The vehicle's id, as [`VehicleState::name`] reports it.
    pub name: String,
    /// When the vehicle joins its first lane's insertion backlog, s.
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
    /// The vehicles of route files, with their types and SUMO's departure rules.
    Routes(Realisation),
}

/// A vehicle type as the engine uses it: the model's parameters, the plan's cheap bounds and
/// the emission model.
#[derive(Debug, Clone)]
pub(crate) struct TypeData {
    pub(crate) params: VehicleType,
    pub(crate) bounds: Bounds,
    pub(crate) emitter: Emitter,
    /// CO2 and fuel rates standing still, mg/s.
    pub(crate) standing_mg_per_s: (f64, f64),
    /// 0.5 / the apparent deceleration (for followers' cheap bounds).
    pub(crate) half_inv_apparent: f64,
    /// SUMO vehicle class (for lane permissions).
    pub(crate) vclass: String,
    /// LC2013's parameters (`crate::lane_change`).
    pub(crate) lc: crate::lane_change::Lc2013,
}

impl TypeData {
    pub(crate) fn new(params: VehicleType, emitter: Emitter, vclass: &str) -> TypeData {
        TypeData {
            params,
            bounds: Bounds::new(params.decel_mps2, params.tau_s),
            emitter,
            standing_mg_per_s: emitter.rates_mg_per_s(0.0, 0.0),
            half_inv_apparent: 0.5 / params.apparent_decel_mps2,
            vclass: vclass.to_string(),
            lc: crate::lane_change::Lc2013::default(),
        }
    }
}

/// Position and speed of one vehicle, as SUMO's `--fcd-output` reports them.
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleState {
    /// The vehicle's id: an explicit departure's name, else `veh<serial>`.
    pub name: String,
    /// The lane its front is on.
    pub lane: LaneId,
    /// Its front's position, m from the lane's start.
    pub pos_m: f64,
    /// Its speed after the last step, m/s.
    pub speed_mps: f64,
}

/// The native engine. Cloning it copies its whole state — vehicles, backlogs, pending
/// arrivals, random streams, detectors, emission totals — so a clone continues exactly as the
/// original would (see [`Engine::snapshot`]).
#[derive(Clone)]
pub struct Engine {
    /// The vehicle type of a run with one (every vehicle's, when not `mixed`).
    pub(crate) vtype: VehicleType,
    /// The run's vehicle types (one, the engine's `vtype`, unless `mixed`).
    pub(crate) types: Vec<TypeData>,
    /// Whether vehicles have types of their own (route files): the step then reads each
    /// vehicle's type; otherwise every vehicle is a passenger car of type `vtype`.
    pub(crate) mixed: bool,
    /// The route files' vehicles not yet in the network.
    pub(crate) routes: Option<RouteDepartures>,
    /// The longest vehicle of a run with a type per vehicle, m.
    pub(crate) max_length_m: f64,
    /// The net's lanes, for their vehicle-class permissions (route files only).
    pub(crate) permissions: Vec<greentime_scenario::Lane>,
    /// The cheap bounds of the plan, for the vehicle type.
    pub(crate) bounds: Bounds,
    pub(crate) lanes: Vec<LaneState>,
    pub(crate) paths: Vec<Path>,
    pub(crate) signal: Vec<u8>,
    pub(crate) time_s: u32,
    // departures
    pub(crate) flow_path: Vec<u32>,
    pub(crate) arrivals: Option<ArrivalStream>,
    /// Flows arriving this step (a reused buffer).
    pub(crate) arriving: Vec<usize>,
    pub(crate) explicit: VecDeque<(u32, Pending)>,
    pub(crate) names: Vec<String>,
    /// Lanes where vehicles enter the network.
    pub(crate) entry_lanes: Vec<LaneId>,
    /// Vehicles in all the lane backlogs (none, on most steps).
    pub(crate) backlogged: usize,
    /// Vehicles generated by the Poisson flows so far (their serial numbers).
    pub(crate) generated: u32,
    pub(crate) rng_speed: Pcg64Mcg,
    pub(crate) rng_dawdle: Pcg64Mcg,
    // detectors
    pub(crate) controlled: Vec<LaneId>,
    pub(crate) readings: Vec<LaneReading>,
    pub(crate) outgoing: Vec<LaneId>,
    pub(crate) outgoing_readings: Vec<LaneReading>,
    pub(crate) emissions: RunTotals,
    /// Vehicles handed over to their next lane during the move (a reused buffer).
    pub(crate) transfers: Vec<(Vehicle, LaneId)>,
    /// The readings kept (see [`EngineConfig::sensors`]).
    pub(crate) sensors: Sensors,
    /// Whether the CPU has x86-64-v3's features (see [`Engine::advance_fastest`]).
    pub(crate) x86_64_v3: bool,
    /// The net's links and their foes, when some link yields (permissive greens).
    pub(crate) right_of_way: Option<std::sync::Arc<RightOfWay>>,
    /// For each link of the right of way, the static part of its junction-leader search.
    pub(crate) foe_conflicts: std::sync::Arc<Vec<Vec<crate::foe_conflicts::FoeConflict>>>,
    /// Whether some link must yield to foes at the same time green: the step then plans each
    /// vehicle's links and lets it pass only those open to it (`crate::yielding`).
    pub(crate) yielding: bool,
    /// Every vehicle's plan of the links ahead this step, in the order the plan visits the
    /// vehicles (lane by lane, front first), and the span of each vehicle that planned any
    /// (cells, as the plan reads the network).
    pub(crate) link_items: std::cell::RefCell<Vec<LinkItem>>,
    pub(crate) item_spans: std::cell::RefCell<Vec<crate::approach::ItemSpan>>,
    /// The approaches registered at each link this step.
    pub(crate) approaches: Vec<Vec<Approach>>,
    /// When each vehicle entered the junction (who leads inside it).
    pub(crate) entry_times: crate::junction_leaders::EntryBook,
    /// Beyond the no-binding distance, how much farther a vehicle must be from its lane's end
    /// for the links past the first to be left out of its plan: what the junction's lanes,
    /// crossings and the longest vehicle can take off a gap, m.
    pub(crate) yield_margin_m: f64,
    /// Lane changing, when switched on ([`Engine::enable_lane_changes`]).
    pub(crate) lane_changing: Option<Box<crate::lane_change::LaneChanging>>,
}

impl Engine {
    /// Builds an engine for `scenario` with the given departures.
    pub fn new(scenario: &Scenario, departures: Departures, config: EngineConfig) -> Engine {
        let n_links = scenario
            .net
            .traffic_lights
            .iter()
            .find(|(id, _)| *id == scenario.traffic_light)
            .map_or(0, |(_, n)| *n);
        let mut engine = Engine {
            vtype: config.vtype,
            types: vec![TypeData::new(
                config.vtype,
                Emitter::passenger(),
                "passenger",
            )],
            mixed: false,
            routes: None,
            permissions: Vec::new(),
            max_length_m: config.vtype.length_m,
            bounds: Bounds::new(config.vtype.decel_mps2, config.vtype.tau_s),
            lanes: build_lanes(scenario),
            paths: Vec::new(),
            signal: vec![b'r'; n_links],
            time_s: config.begin_s,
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
            readings: initial_readings(scenario.controlled_lanes.len(), config.sensors),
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
            right_of_way: None,
            foe_conflicts: Default::default(),
            yielding: false,
            link_items: Default::default(),
            item_spans: Default::default(),
            approaches: Vec::new(),
            entry_times: Default::default(),
            yield_margin_m: 0.0,
            lane_changing: None,
        };
        let permissive = greentime_scenario::support::yielding_greens(scenario);
        // a minor link at an unsignalised junction on the way (a priority junction's `m`)
        let net = &scenario.net;
        let unsignalised_minor = net
            .connections
            .iter()
            .any(|c| c.tl.is_none() && !net.lanes[c.from].internal && !c.state.starts_with('M'));
        if !permissive.is_empty() || unsignalised_minor {
            let tl: Vec<usize> = permissive.iter().map(|&(_, ix)| ix).collect();
            let row = RightOfWay::new(&scenario.net, &tl);
            engine.approaches = vec![Vec::new(); row.links.len()];
            engine.foe_conflicts =
                std::sync::Arc::new(crate::foe_conflicts::foe_conflicts(&row, &engine.lanes));
            engine.right_of_way = Some(std::sync::Arc::new(row));
            engine.yielding = true;
            let longest_internal = scenario
                .net
                .lanes
                .iter()
                .filter(|l| l.internal)
                .map(|l| l.length_m)
                .fold(0.0, f64::max);
            // (the longest vehicle is added once the types are known, below)
            engine.yield_margin_m = 3.0 * longest_internal + 1.0;
            // impatience grows with the waiting time
            engine.sensors.waiting = true;
        }
        engine.add_departures(scenario, departures, config.seed);
        if engine.yielding {
            let min_gap = engine
                .types
                .iter()
                .map(|t| t.params.min_gap_m)
                .fold(engine.vtype.min_gap_m, f64::max);
            engine.yield_margin_m += engine.max_length_m + min_gap;
        }
        engine
    }

    /// One step: plan every vehicle from the previous state, move every vehicle (handing
    /// vehicles on to their next lane or letting them arrive), insert, then publish the readings.
    #[inline(always)]
    pub(crate) fn advance(&mut self) -> StepStats {
        if self.yielding {
            self.advance_as::<true>()
        } else {
            self.advance_as::<false>()
        }
    }

    /// [`Engine::advance`] for an engine whose links yield (`YIELDING`, [`Engine::yielding`])
    /// or do not: compiled apart, so that neither step's code shapes the other's.
    #[inline(always)]
    pub(crate) fn advance_as<const YIELDING: bool>(&mut self) -> StepStats {
        self.plan_all::<YIELDING>();
        if YIELDING {
            self.register_approaches();
            self.yield_at_links();
        }
        let moved = self.move_all();
        if let Some(lc) = self.lane_changing.as_deref_mut() {
            lc.prepare_step();
            self.change_lanes();
        }
        self.generate(self.time_s);
        let (departed, inserted_halting) = if self.routes.is_some() {
            self.insert_routes()
        } else {
            self.insert()
        };
        self.publish_readings();
        self.time_s += 1;
        StepStats {
            halting: moved.halting + inserted_halting,
            departed,
            arrived: moved.arrived,
        }
    }

    /// The right-of-way table of a yielding engine.
    pub(crate) fn row(&self) -> &RightOfWay {
        self.right_of_way
            .as_deref()
            .expect("only a yielding engine plans links")
    }

    /// The speed limit of a vehicle with `speed_factor` on `lane`.
    #[inline]
    pub(crate) fn lane_limit(&self, lane: LaneId, speed_factor: f64) -> f64 {
        (self.lanes[lane].speed_mps * speed_factor).min2(self.vtype.max_speed_mps)
    }

    /// The speed limit of `veh` on `lane`: the lane's times its speed factor, within its
    /// type's top speed.
    #[inline]
    pub(crate) fn vehicle_limit(&self, lane: LaneId, veh: &Vehicle) -> f64 {
        let max = if self.mixed {
            self.types[veh.vt as usize].params.max_speed_mps
        } else {
            self.vtype.max_speed_mps
        };
        (self.lanes[lane].speed_mps * veh.speed_factor).min2(max)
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
}

impl Simulator for Engine {
    fn set_signal(&mut self, state: &str) -> Result<(), SimError> {
        if state.len() != self.signal.len() || !state.bytes().all(|c| b"Ggyr".contains(&c)) {
            return Err(SimError::Invalid(format!(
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
