//! The SUMO backend: `sumo` driven over TraCI behind the same [`Simulator`] trait as the native
//! engine. The route file comes from the same demand; the signal is set per decision; per-lane
//! readings arrive by subscription in one round trip per step; CO2 and fuel come from tripinfo.

use std::collections::{HashMap, HashSet, VecDeque};
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::sync::Arc;
use std::time::{Duration, Instant};

use greentime_scenario::routes::Realisation;
use greentime_scenario::{ArrivalStream, Demand, Scenario, VehicleType};
use greentime_simulator::{LaneReading, RunTotals, Sensors, SimError, Simulator, StepStats};
use greentime_traci::constants::{
    CMD_SET_TL_VARIABLE, CMD_SUBSCRIBE_EDGE_VARIABLE, CMD_SUBSCRIBE_INDUCTIONLOOP_VARIABLE,
    CMD_SUBSCRIBE_LANE_VARIABLE, CMD_SUBSCRIBE_SIM_VARIABLE, INVALID_DOUBLE_VALUE,
    LAST_STEP_TIME_SINCE_DETECTION, LAST_STEP_VEHICLE_HALTING_NUMBER, LAST_STEP_VEHICLE_NUMBER,
    RESPONSE_SUBSCRIBE_EDGE_VARIABLE, RESPONSE_SUBSCRIBE_INDUCTIONLOOP_VARIABLE,
    RESPONSE_SUBSCRIBE_LANE_VARIABLE, RESPONSE_SUBSCRIBE_SIM_VARIABLE, TL_RED_YELLOW_GREEN_STATE,
    VAR_ARRIVED_VEHICLES_NUMBER, VAR_DEPARTED_VEHICLES_IDS, VAR_DEPARTED_VEHICLES_NUMBER,
    VAR_WAITING_TIME,
};
use greentime_traci::{Batch, Connection, InFlight, Value, connect_with_retry, free_port};

use crate::core_share::SharedCore;
use crate::export::{DETECTOR_PREFIX, Routes, export_scenario};
use crate::locate::find_checked_sumo;
use crate::reaper::{SumoChild, TempFolder, sumo_command};
use crate::standalone::read_tripinfo_emissions;

/// Most step requests in flight at once.
const PIPELINE_DEPTH: u32 = 64;

/// The SUMO release the backend is validated against.
pub const SUMO_VERSION: &str = "1.28.0";

/// Where SUMO's vehicles come from.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum SumoArrivals {
    /// The arrival times greentime draws for the run's seed, the same the native engine uses
    /// (common random numbers: the two simulators differ only in their models).
    #[default]
    Shared,
    /// SUMO's own Poisson flows (`period="exp(rate)"`), drawn by SUMO from its seed.
    Flows,
}

/// Where SUMO runs relative to the thread that drives it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum CoreSharing {
    /// SUMO and the driving thread pinned to one CPU (the one fewest other runs of the
    /// process use) and scheduled `SCHED_BATCH`, which makes each reply a hand-over on one
    /// core instead of a cross-core wake-up and lets SUMO work through the pipelined steps
    /// without being preempted (see `core_share.rs`); the thread gets its former CPUs and
    /// policy back when the run ends.
    #[default]
    OneCore,
    /// Both wherever the scheduler puts them.
    Free,
}

/// How to run SUMO.
#[derive(Debug, Clone, Default)]
pub struct SumoOptions {
    pub arrivals: SumoArrivals,
    /// Path of the `sumo` binary (default: found by [`find_sumo`]).
    pub sumo_bin: Option<PathBuf>,
    pub seed: u64,
    /// Arrivals are generated up to this time, s.
    pub horizon_s: u32,
    pub vtype: VehicleType,
    /// Keep SUMO's files (routes, tripinfo, stderr) here instead of a temporary directory.
    pub keep_dir: Option<PathBuf>,
    /// The readings beyond the basic ones to subscribe to (they cost SUMO time every step).
    pub sensors: Sensors,
    /// Where SUMO runs relative to the driving thread (default: on its core).
    pub cores: CoreSharing,
    /// When the run begins, s (SUMO's `--begin`).
    pub begin_s: u32,
    /// How long SUMO may take from its start to accepting the TraCI connection, all attempts
    /// together (default [`DEFAULT_START_TIMEOUT`]).
    pub start_timeout: Option<Duration>,
}

/// How long SUMO may take to load its inputs and accept the TraCI connection.
pub const DEFAULT_START_TIMEOUT: Duration = Duration::from_secs(30);

enum WorkDir {
    Temp(TempFolder),
    Kept(PathBuf),
}

impl WorkDir {
    fn path(&self) -> &Path {
        match self {
            WorkDir::Temp(t) => t.path(),
            WorkDir::Kept(p) => p,
        }
    }
}

/// A running SUMO instance.
pub struct SumoSim {
    child: SumoChild,
    /// Set while SUMO and the driving thread share a CPU.
    core: Option<SharedCore>,
    conn: Option<Connection>,
    dir: WorkDir,
    traffic_light: String,
    controlled: Vec<String>,
    readings: Vec<LaneReading>,
    /// Vehicles on each controlled lane after the last step. Vehicles enter a controlled
    /// (incoming) lane only by insertion and leave it only across its stop line, so the
    /// crossings of a step are: before + inserted − after.
    on_lane: Vec<u32>,
    /// Index of each controlled lane id.
    lane_index: HashMap<String, usize>,
    outgoing: Vec<String>,
    outgoing_readings: Vec<LaneReading>,
    sensors: Sensors,
    /// Index of each outgoing lane id.
    outgoing_index: HashMap<String, usize>,
    /// Controlled-lane index of the vehicles of each route-file flow (the id up to the last '.').
    flow_lane: HashMap<String, usize>,
    /// The ids of the net's lanes, edges, traffic lights and the detectors: sent whatever
    /// their length, since SUMO knows them (see `greentime_traci::MAX_ID_LEN`).
    known: Arc<HashSet<String>>,
    signal: String,
    pending_signal: Option<String>,
    /// Steps the current signal state is known to hold for (see `Simulator::hold_signal`).
    held: u32,
    /// Requests sent whose replies are not read yet, oldest first.
    in_flight: VecDeque<InFlight>,
    steps_in_flight: u32,
    time_s: u32,
}

fn err(e: impl std::fmt::Display) -> SimError {
    SimError(e.to_string())
}

impl SumoSim {
    /// Writes the scenario for `demand`, starts `sumo`, connects and subscribes.
    pub fn launch(
        scenario: &Scenario,
        demand: &Demand,
        opts: &SumoOptions,
    ) -> Result<SumoSim, SimError> {
        Self::launch_with(scenario, Some(demand), None, opts)
    }

    /// As [`SumoSim::launch`], with one run's vehicles of route files.
    pub fn launch_vehicles(
        scenario: &Scenario,
        real: &Realisation,
        opts: &SumoOptions,
    ) -> Result<SumoSim, SimError> {
        if opts.sensors.counts {
            return Err(SimError(
                "the stop-line counts (Sensors::counts) come from the study's flow ids on the SUMO backend; with route files they are not available there (run the native engine, or a controller without counts)".into(),
            ));
        }
        Self::launch_with(scenario, None, Some(real), opts)
    }

    fn launch_with(
        scenario: &Scenario,
        demand: Option<&Demand>,
        real: Option<&Realisation>,
        opts: &SumoOptions,
    ) -> Result<SumoSim, SimError> {
        let bin = find_checked_sumo(opts.sumo_bin.as_deref()).map_err(err)?;
        let dir = match &opts.keep_dir {
            Some(p) => WorkDir::Kept(p.clone()),
            None => WorkDir::Temp(
                TempFolder::new()
                    .map_err(|e| SimError(format!("cannot create a temporary directory: {e}")))?,
            ),
        };
        let arrivals;
        let routes = match (demand, real) {
            (_, Some(real)) => Routes::Realisation(real),
            (Some(demand), None) => match opts.arrivals {
                SumoArrivals::Flows => Routes::Demand(demand),
                SumoArrivals::Shared => {
                    arrivals =
                        ArrivalStream::new(demand.clone(), opts.seed).collect(opts.horizon_s);
                    Routes::Arrivals(demand, &arrivals)
                }
            },
            (None, None) => return Err(SimError("no demand for SUMO".into())),
        };
        let exported = export_scenario(
            dir.path(),
            scenario,
            routes,
            &opts.vtype,
            None,
            opts.horizon_s,
        )
        .map_err(err)?;
        let stderr_path = dir.path().join("sumo.stderr");
        let timeout = opts.start_timeout.unwrap_or(DEFAULT_START_TIMEOUT);
        let started = Instant::now();
        let mut last_error = None;
        // the port may be taken between picking and SUMO binding it: SUMO exits, and is
        // started again on a new port, within the one start-up deadline
        for _attempt in 0..3 {
            let left = timeout.saturating_sub(started.elapsed());
            if left.is_zero() {
                break;
            }
            let port = free_port().map_err(err)?;
            let stderr = std::fs::File::create(&stderr_path)
                .map_err(|e| SimError(format!("{}: {e}", stderr_path.display())))?;
            let mut cmd = sumo_command(&bin);
            cmd.arg("-n")
                .arg(&exported.net)
                .arg("-r")
                .arg(&exported.routes)
                .args([
                    "--remote-port",
                    &port.to_string(),
                    "--num-clients",
                    "1",
                    "--seed",
                    &opts.seed.to_string(),
                ])
                .args(["--begin", &opts.begin_s.to_string()])
                .args([
                    "--step-length",
                    "1",
                    "--no-step-log",
                    "true",
                    "--duration-log.disable",
                    "true",
                    "--no-warnings",
                    "true",
                ])
                .arg("--tripinfo-output")
                .arg(dir.path().join("tripinfo.xml"))
                .args(["--device.emissions.probability", "1"])
                .args(
                    opts.sensors
                        .detectors
                        .then(|| ["-a".into(), exported.detectors.clone().into_os_string()])
                        .into_iter()
                        .flatten(),
                )
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(stderr);
            let mut child = SumoChild::spawn(&mut cmd)
                .map_err(|e| SimError(format!("cannot start {}: {e}", bin.display())))?;
            match connect_with_retry(port, child.child_mut(), left) {
                Ok(conn) => {
                    let core = (opts.cores == CoreSharing::OneCore)
                        .then(|| SharedCore::pin(child.id()))
                        .flatten();
                    return Self::start(child, core, conn, dir, scenario, demand, opts);
                }
                Err(e) => {
                    let _ = child.kill();
                    let _ = child.wait();
                    let said = read_tail(&stderr_path);
                    let said = if said.is_empty() {
                        String::new()
                    } else {
                        format!("; sumo said: {said}")
                    };
                    if matches!(e, greentime_traci::TraciError::Timeout(_)) {
                        return Err(SimError(format!(
                            "{} did not accept a TraCI connection within {:.1} s of its start (the start-up limit is {} s: it is still loading its inputs, or hung), so it was stopped{said}",
                            bin.display(),
                            started.elapsed().as_secs_f64(),
                            timeout.as_secs_f64()
                        )));
                    }
                    last_error = Some(format!("{e}{said}"));
                }
            }
        }
        Err(SimError(format!(
            "could not connect to sumo within {} s: {}",
            timeout.as_secs_f64(),
            last_error.unwrap_or_else(|| "no time left to start it".into())
        )))
    }

    fn start(
        child: SumoChild,
        core: Option<SharedCore>,
        mut conn: Connection,
        dir: WorkDir,
        scenario: &Scenario,
        demand: Option<&Demand>,
        opts: &SumoOptions,
    ) -> Result<SumoSim, SimError> {
        let sensors = opts.sensors;
        let controlled: Vec<String> = scenario
            .controlled_lane_ids()
            .into_iter()
            .map(str::to_string)
            .collect();
        let flow_lane = demand
            .map(|d| flow_lanes(scenario, d, &controlled))
            .unwrap_or_default();
        let outgoing: Vec<String> = if sensors.outgoing {
            scenario
                .outgoing_lane_ids()
                .into_iter()
                .map(str::to_string)
                .collect()
        } else {
            Vec::new()
        };
        let net = &scenario.net;
        let known: HashSet<String> = net
            .lanes
            .iter()
            .flat_map(|l| {
                [
                    l.id.clone(),
                    format!("{DETECTOR_PREFIX}{}", l.id),
                    l.edge.clone(),
                ]
            })
            .chain(net.traffic_lights.iter().map(|(id, _)| id.clone()))
            .collect();
        let mut sim = SumoSim {
            known: Arc::new(known),
            child,
            core,
            conn: None,
            dir,
            traffic_light: scenario.traffic_light.clone(),
            readings: vec![
                LaneReading {
                    waiting_s: if sensors.waiting { 0.0 } else { f64::NAN },
                    since_detection_s: if sensors.detectors { 0.0 } else { f64::NAN },
                    ..LaneReading::default()
                };
                controlled.len()
            ],
            sensors,
            on_lane: vec![0; controlled.len()],
            lane_index: controlled
                .iter()
                .enumerate()
                .map(|(i, l)| (l.clone(), i))
                .collect(),
            flow_lane,
            controlled,
            outgoing_readings: vec![LaneReading::default(); outgoing.len()],
            outgoing_index: outgoing
                .iter()
                .enumerate()
                .map(|(i, l)| (l.clone(), i))
                .collect(),
            outgoing,
            signal: String::new(),
            pending_signal: None,
            held: 0,
            in_flight: VecDeque::new(),
            steps_in_flight: 0,
            time_s: opts.begin_s,
        };
        let result = (|| -> Result<(), SimError> {
            let (api, software) = conn.get_version().map_err(err)?;
            if !software.contains(SUMO_VERSION) {
                return Err(SimError(format!(
                    "TraCI server is `{software}` (API {api}); expected SUMO {SUMO_VERSION}"
                )));
            }
            if let Some(lane) = sim
                .outgoing
                .iter()
                .find(|l| sim.lane_index.contains_key(*l))
            {
                // SUMO keeps one subscription per lane: the second would replace the first
                return Err(SimError(format!(
                    "lane {lane} is both a controlled and an outgoing lane of the scenario; the SUMO backend reads each lane once, so the downstream readings cannot be combined with this net"
                )));
            }
            let (begin, end) = (INVALID_DOUBLE_VALUE, INVALID_DOUBLE_VALUE);
            let mut batch = Batch::with_known_ids(sim.known.clone());
            batch.subscribe(
                CMD_SUBSCRIBE_SIM_VARIABLE,
                "",
                // the departed ids tell on which lane each vehicle was inserted (for the
                // crossings), the number suffices otherwise
                &[
                    if sensors.counts {
                        VAR_DEPARTED_VEHICLES_IDS
                    } else {
                        VAR_DEPARTED_VEHICLES_NUMBER
                    },
                    VAR_ARRIVED_VEHICLES_NUMBER,
                ],
                begin,
                end,
            );
            let mut lane_vars = vec![LAST_STEP_VEHICLE_HALTING_NUMBER];
            if sensors.waiting {
                lane_vars.push(VAR_WAITING_TIME);
            }
            if sensors.counts {
                lane_vars.push(LAST_STEP_VEHICLE_NUMBER);
            }
            for lane in &sim.controlled {
                batch.subscribe(CMD_SUBSCRIBE_LANE_VARIABLE, lane, &lane_vars, begin, end);
            }
            for lane in sim.controlled.iter().filter(|_| sensors.detectors) {
                batch.subscribe(
                    CMD_SUBSCRIBE_INDUCTIONLOOP_VARIABLE,
                    &format!("{DETECTOR_PREFIX}{lane}"),
                    &[LAST_STEP_TIME_SINCE_DETECTION],
                    begin,
                    end,
                );
            }
            // the rest of the network's halting vehicles: SUMO evaluates every subscribed
            // variable every step (~0.8 µs each), so whole edges where it can
            let (edges, mut lanes) = uncontrolled_halting_sources(scenario, &sim.controlled);
            for edge in &edges {
                batch.subscribe(
                    CMD_SUBSCRIBE_EDGE_VARIABLE,
                    edge,
                    &[LAST_STEP_VEHICLE_HALTING_NUMBER],
                    begin,
                    end,
                );
            }
            // one subscription per lane: a second one on the same lane would replace the first
            for lane in &sim.outgoing {
                let halting_too = lanes
                    .iter()
                    .position(|l| l == lane)
                    .map(|i| lanes.remove(i));
                let vars: &[u8] = if halting_too.is_some() {
                    &[LAST_STEP_VEHICLE_NUMBER, LAST_STEP_VEHICLE_HALTING_NUMBER]
                } else {
                    &[LAST_STEP_VEHICLE_NUMBER]
                };
                batch.subscribe(CMD_SUBSCRIBE_LANE_VARIABLE, lane, vars, begin, end);
            }
            for lane in &lanes {
                batch.subscribe(
                    CMD_SUBSCRIBE_LANE_VARIABLE,
                    lane,
                    &[LAST_STEP_VEHICLE_HALTING_NUMBER],
                    begin,
                    end,
                );
            }
            for reply in conn.send_batch(&batch).map_err(err)? {
                reply.map_err(err)?;
            }
            Ok(())
        })();
        sim.conn = Some(conn);
        match result {
            Ok(()) => Ok(sim),
            Err(e) => Err(sim.fail(e)),
        }
    }

    /// Turns an error into one that says what SUMO reported, after stopping it.
    fn fail(&mut self, e: SimError) -> SimError {
        self.conn = None;
        let _ = self.child.kill();
        let status = self.child.wait().map(|s| s.to_string()).unwrap_or_default();
        let text = std::fs::read_to_string(self.dir.path().join("sumo.stderr")).unwrap_or_default();
        let said = tail_of(&beyond(&text, &e.0));
        let said = if said.is_empty() {
            String::new()
        } else {
            format!("; sumo said: {said}")
        };
        SimError(format!(
            "SUMO backend at t = {} s: {} (sumo {status}){said}",
            self.time_s, e.0
        ))
    }

    /// The CPU SUMO and the driving thread share, when they were pinned to one
    /// ([`CoreSharing::OneCore`]).
    pub fn shared_cpu(&self) -> Option<usize> {
        self.core.as_ref().map(SharedCore::cpu)
    }

    /// Process id of the `sumo` child.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// The directory holding SUMO's files.
    pub fn dir(&self) -> &Path {
        self.dir.path()
    }
}

/// The controlled-lane index of every flow id prefix the route file uses.
fn flow_lanes(
    scenario: &Scenario,
    demand: &Demand,
    controlled: &[String],
) -> HashMap<String, usize> {
    let mut out = HashMap::new();
    for flow in &demand.flows {
        let m = &scenario.movements[flow.movement];
        let lane = format!("{}_{}", m.from_edge, flow.depart_lane);
        if let Some(i) = controlled.iter().position(|c| *c == lane) {
            out.insert(format!("{}_{}", m.name, flow.depart_lane), i);
            for iv in 0..demand.intervals.len() {
                out.insert(format!("{}_{}_{iv}", m.name, flow.depart_lane), i);
            }
        }
    }
    out
}

/// Where the halting vehicles off the controlled lanes are counted: (edges none of whose lanes
/// is controlled, the other uncontrolled lanes one by one). With the controlled lanes they
/// cover the network once, so their halting counts sum to SUMO's network-wide count.
fn uncontrolled_halting_sources(
    scenario: &Scenario,
    controlled: &[String],
) -> (Vec<String>, Vec<String>) {
    let lanes = &scenario.net.lanes;
    let is_controlled = |id: &str| controlled.iter().any(|c| c == id);
    let mut edges: Vec<String> = Vec::new();
    let mut single: Vec<String> = Vec::new();
    for lane in lanes.iter().filter(|l| !is_controlled(&l.id)) {
        let whole_edge = lanes
            .iter()
            .filter(|o| o.edge == lane.edge)
            .all(|o| !is_controlled(&o.id));
        if !whole_edge {
            single.push(lane.id.clone());
        } else if !edges.contains(&lane.edge) {
            edges.push(lane.edge.clone());
        }
    }
    (edges, single)
}

/// The last lines SUMO wrote to `path`, each distinct line once (SUMO repeats an error once
/// per object it concerns), joined with ` | `.
fn read_tail(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    tail_of(&text)
}

/// The lines of SUMO's output that `error` does not already say (SUMO also prints the error it
/// answers a TraCI command with).
fn beyond(text: &str, error: &str) -> String {
    text.lines()
        .filter(|l| {
            let core = l.trim().trim_start_matches("Error: ");
            let core = match core.strip_prefix("Answered with error to command ") {
                Some(rest) => rest.split_once(": ").map_or(rest, |(_, r)| r),
                None => core,
            };
            core.is_empty() || !error.contains(core.trim_end_matches('.'))
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn tail_of(text: &str) -> String {
    let mut lines: Vec<(&str, usize)> = Vec::new();
    for l in text.lines().map(str::trim).filter(|l| !l.is_empty()) {
        match lines.iter_mut().find(|(seen, _)| *seen == l) {
            Some((_, n)) => *n += 1,
            None => lines.push((l, 1)),
        }
    }
    lines[lines.len().saturating_sub(5)..]
        .iter()
        .map(|&(l, n)| {
            if n > 1 {
                format!("{l} (×{n})")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join(" | ")
}

impl Simulator for SumoSim {
    fn lane_ids(&self) -> Vec<String> {
        self.controlled.clone()
    }

    fn set_signal(&mut self, state: &str) -> Result<(), SimError> {
        if state != self.signal {
            self.signal = state.to_string();
            self.pending_signal = Some(state.to_string());
        }
        Ok(())
    }

    fn hold_signal(&mut self, steps: u32) {
        self.held = steps;
    }

    fn step(&mut self) -> Result<StepStats, SimError> {
        let Some(conn) = self.conn.as_mut() else {
            return Err(SimError("the SUMO connection is closed".into()));
        };
        let result = (|| -> Result<StepStats, SimError> {
            if let Some(state) = self.pending_signal.take() {
                let mut set = Batch::with_known_ids(self.known.clone());
                set.set(
                    CMD_SET_TL_VARIABLE,
                    TL_RED_YELLOW_GREEN_STATE,
                    &self.traffic_light,
                    &Value::String(state),
                );
                self.in_flight.push_back(conn.send(&set).map_err(err)?);
            }
            // pipeline the steps the signal is known to hold for, so that SUMO never waits for
            // a round trip in the middle of a green (see `Connection::send`)
            let wanted = self.held.clamp(1, PIPELINE_DEPTH);
            while self.steps_in_flight < wanted {
                let mut step = Batch::with_known_ids(self.known.clone());
                step.step(0.0);
                self.in_flight.push_back(conn.send(&step).map_err(err)?);
                self.steps_in_flight += 1;
            }
            self.held = self.held.saturating_sub(1);
            // replies come in order: the signal's status, then this step's results
            loop {
                let in_flight = self.in_flight.pop_front().expect("a step was sent");
                let is_step = in_flight.is_step();
                for reply in conn.receive(in_flight).map_err(err)? {
                    reply.map_err(err)?;
                }
                if is_step {
                    self.steps_in_flight -= 1;
                    break;
                }
            }
            let results = conn.subscription_results();
            let mut stats = StepStats::default();
            let mut inserted = vec![0u32; self.on_lane.len()];
            for r in results
                .iter()
                .filter(|r| r.domain_response == RESPONSE_SUBSCRIBE_SIM_VARIABLE)
            {
                let ids = r
                    .get(VAR_DEPARTED_VEHICLES_IDS)
                    .and_then(Value::as_string_list)
                    .unwrap_or(&[]);
                stats.departed = if self.sensors.counts {
                    ids.len() as u32
                } else {
                    r.i32(VAR_DEPARTED_VEHICLES_NUMBER).unwrap_or(0).max(0) as u32
                };
                for id in ids {
                    let flow = id.rsplit_once('.').map_or(id.as_str(), |(f, _)| f);
                    if let Some(&i) = self.flow_lane.get(flow) {
                        inserted[i] += 1;
                    }
                }
                stats.arrived = r.i32(VAR_ARRIVED_VEHICLES_NUMBER).unwrap_or(0).max(0) as u32;
            }
            for r in results {
                let vehicles = || r.i32(LAST_STEP_VEHICLE_NUMBER).unwrap_or(0).max(0) as u32;
                // 0 where not subscribed (an outgoing lane whose edge is counted as a whole)
                let halting = r.i32(LAST_STEP_VEHICLE_HALTING_NUMBER).unwrap_or(0).max(0) as u32;
                if r.domain_response == RESPONSE_SUBSCRIBE_EDGE_VARIABLE {
                    stats.halting += halting;
                    continue;
                }
                if r.domain_response == RESPONSE_SUBSCRIBE_INDUCTIONLOOP_VARIABLE {
                    let lane = r.id.strip_prefix(DETECTOR_PREFIX).unwrap_or(&r.id);
                    if let Some(&i) = self.lane_index.get(lane) {
                        // NaN, never "occupied", if SUMO sent something else
                        self.readings[i].since_detection_s =
                            r.f64(LAST_STEP_TIME_SINCE_DETECTION).unwrap_or(f64::NAN);
                    }
                    continue;
                }
                if r.domain_response != RESPONSE_SUBSCRIBE_LANE_VARIABLE {
                    continue;
                }
                stats.halting += halting;
                if let Some(&i) = self.outgoing_index.get(&r.id) {
                    self.outgoing_readings[i].vehicles = vehicles();
                    continue;
                }
                if let Some(&i) = self.lane_index.get(&r.id) {
                    let reading = &mut self.readings[i];
                    reading.halting = halting;
                    if self.sensors.waiting {
                        reading.waiting_s = r.f64(VAR_WAITING_TIME).unwrap_or(f64::NAN);
                    }
                    if self.sensors.counts {
                        let vehicles = vehicles();
                        reading.crossed +=
                            u64::from((self.on_lane[i] + inserted[i]).saturating_sub(vehicles));
                        reading.vehicles = vehicles;
                        self.on_lane[i] = vehicles;
                    }
                }
            }
            Ok(stats)
        })();
        match result {
            Ok(stats) => {
                self.time_s += 1;
                Ok(stats)
            }
            Err(e) => Err(self.fail(e)),
        }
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
        let Some(mut conn) = self.conn.take() else {
            return Err(SimError("the SUMO connection is already closed".into()));
        };
        // steps sent ahead on a promise the caller did not use up: read their replies first
        while let Some(in_flight) = self.in_flight.pop_front() {
            if let Err(e) = conn.receive(in_flight) {
                return Err(self.fail(err(e)));
            }
        }
        self.steps_in_flight = 0;
        if let Err(e) = conn.close() {
            return Err(self.fail(err(e)));
        }
        let status = self
            .child
            .wait()
            .map_err(|e| SimError(format!("waiting for sumo: {e}")))?;
        self.core = None; // the thread's CPUs back
        if !status.success() {
            return Err(SimError(format!(
                "sumo exited with {status}: {}",
                read_tail(&self.dir.path().join("sumo.stderr"))
            )));
        }
        // SUMO deletes a vehicle it cannot insert at its given speed before a link that the
        // one-state program greentime drives never shows green (standalone, with the whole
        // program, it waits for the green): a run that lost vehicles so is an error, not a
        // smaller count
        let stderr =
            std::fs::read_to_string(self.dir.path().join("sumo.stderr")).unwrap_or_default();
        let dropped: Vec<&str> = stderr
            .lines()
            .filter(|l| l.contains("will not be able to depart"))
            .collect();
        if let Some(first) = dropped.first() {
            return Err(SimError(format!(
                "SUMO removed {} vehicles it could not insert at their departSpeed ahead of a red light (first: {}); under TraCI it does not wait for the program's green as it does standalone. Give those vehicles a departSpeed SUMO may lower (max, avg, random) or a departPos farther from the stop line",
                dropped.len(),
                first.trim()
            )));
        }
        // tripinfo is complete only once SUMO has exited
        let (arrived, co2_mg, fuel_mg) =
            read_tripinfo_emissions(&self.dir.path().join("tripinfo.xml")).map_err(err)?;
        Ok(RunTotals {
            arrived,
            co2_mg,
            fuel_mg,
        })
    }
}

impl Drop for SumoSim {
    fn drop(&mut self) {
        // never leave a sumo process behind, whatever path led here
        self.conn = None;
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
        }
        let _ = self.child.wait();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sumo_errors_repeated_per_object_are_reported_once() {
        let said = "Error: The tls 'C' is not known.\nError: The tls 'C' is not known.\n\nError: The tls 'C' is not known.\nQuitting (on error).\n";
        assert_eq!(
            tail_of(said),
            "Error: The tls 'C' is not known. (×3) | Quitting (on error)."
        );
        assert_eq!(tail_of("a\nb\n"), "a | b");
        // what the TraCI error already says is not said again
        let error = "SUMO answered command 0xC2 with an error: Traffic light 'X' is not known";
        let said = "Error: Answered with error to command 0xc2: Traffic light 'X' is not known.\nQuitting (on error).\n";
        assert_eq!(tail_of(&beyond(said, error)), "Quitting (on error).");
    }

    #[test]
    fn halting_sources_cover_every_uncontrolled_lane_once() {
        let s = Scenario::default_scenario();
        let all: Vec<String> = s
            .controlled_lane_ids()
            .into_iter()
            .map(str::to_string)
            .collect();
        let (edges, lanes) = uncontrolled_halting_sources(&s, &all);
        // the default net: 4 outgoing and 16 internal edges, no edge half controlled
        assert_eq!(edges.len(), 20, "{edges:?}");
        assert!(lanes.is_empty(), "{lanes:?}");
        assert!(!edges.iter().any(|e| e.ends_with("2C")), "{edges:?}");
        // one lane of an approach left uncontrolled: that lane alone, not its edge
        let fewer: Vec<String> = all.iter().filter(|l| *l != "W2C_0").cloned().collect();
        let (edges, lanes) = uncontrolled_halting_sources(&s, &fewer);
        assert_eq!(lanes, vec!["W2C_0".to_string()]);
        assert_eq!(edges.len(), 20);
        assert!(!edges.contains(&"W2C".to_string()));
        // every lane of the net is counted exactly once: controlled, alone, or in its edge
        for lane in &s.net.lanes {
            let n = usize::from(fewer.contains(&lane.id))
                + usize::from(lanes.contains(&lane.id))
                + usize::from(edges.contains(&lane.edge));
            assert_eq!(n, 1, "{}", lane.id);
        }
    }
}
