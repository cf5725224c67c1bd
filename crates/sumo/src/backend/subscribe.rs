//! The backend's state for a connected `sumo`, and the subscriptions its readings come from.

use std::collections::{HashMap, HashSet, VecDeque};
use std::sync::Arc;

use greentime_scenario::{Demand, Scenario};
use greentime_simulator::{LaneReading, SimError};
use greentime_traci::constants::{
    CMD_GET_VEHICLE_VARIABLE, CMD_SUBSCRIBE_EDGE_VARIABLE, CMD_SUBSCRIBE_INDUCTIONLOOP_VARIABLE,
    CMD_SUBSCRIBE_JUNCTION_CONTEXT, CMD_SUBSCRIBE_LANE_VARIABLE, CMD_SUBSCRIBE_SIM_VARIABLE,
    INVALID_DOUBLE_VALUE, LAST_STEP_TIME_SINCE_DETECTION, LAST_STEP_VEHICLE_HALTING_NUMBER,
    LAST_STEP_VEHICLE_NUMBER, VAR_ARRIVED_VEHICLES_NUMBER, VAR_DEPARTED_VEHICLES_IDS,
    VAR_DEPARTED_VEHICLES_NUMBER, VAR_LANE_ID, VAR_LANEPOSITION, VAR_SPEED, VAR_WAITING_TIME,
};
use greentime_traci::{Batch, Connection};

use super::{SUMO_VERSION, SumoOptions, SumoSim, WorkDir, traci};
use crate::core_share::SharedCore;
use crate::export::DETECTOR_PREFIX;
use crate::locate::SumoError;
use crate::reaper::SumoChild;

impl SumoSim {
    /// The backend for `sumo` just connected: its state, and the subscriptions of the readings
    /// `opts` asks for.
    pub(super) fn start(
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
            // the junctions, for the approach readings' context subscription
            .chain(net.edges.iter().map(|e| e.to.clone()))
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
            controlled_length_m: scenario
                .controlled_lanes
                .iter()
                .map(|&l| net.lanes[l].length_m)
                .collect(),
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
            let (api, software) = conn.get_version().map_err(traci)?;
            if !software.contains(SUMO_VERSION) {
                return Err(SumoError::NotFound(format!(
                    "TraCI server is `{software}` (API {api}); expected SUMO {SUMO_VERSION}"
                ))
                .into());
            }
            if let Some(lane) = sim
                .outgoing
                .iter()
                .find(|l| sim.lane_index.contains_key(*l))
            {
                // SUMO keeps one subscription per lane: the second would replace the first
                return Err(SimError::Invalid(format!(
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
            if sensors.approach {
                // every vehicle's lane, position and speed: an exact reading of where the
                // moving vehicles are (lane-area detectors would count a vehicle in every bin
                // its body overlaps); the range covers the whole net
                let (junction, range_m) = approach_context(scenario)?;
                batch.subscribe_context(
                    CMD_SUBSCRIBE_JUNCTION_CONTEXT,
                    &junction,
                    CMD_GET_VEHICLE_VARIABLE,
                    range_m,
                    &[VAR_LANE_ID, VAR_LANEPOSITION, VAR_SPEED],
                    begin,
                    end,
                );
            }
            // the rest of the network's halting vehicles: SUMO evaluates every subscribed
            // variable every step (see `docs/engine.md`, "Speed"), so whole edges where it can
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
            for reply in conn.send_batch(&batch).map_err(traci)? {
                reply.map_err(traci)?;
            }
            Ok(())
        })();
        sim.conn = Some(conn);
        match result {
            Ok(()) => Ok(sim),
            Err(e) => Err(sim.fail(e)),
        }
    }
}

/// The junction the controlled lanes lead to, and a range around it that holds the whole net
/// (the diagonal of the lanes' bounding box), m.
fn approach_context(scenario: &Scenario) -> Result<(String, f64), SimError> {
    let net = &scenario.net;
    let lane = &net.lanes[*scenario
        .controlled_lanes
        .first()
        .ok_or_else(|| SimError::Invalid("a scenario without controlled lanes".into()))?];
    let junction = net
        .edges
        .iter()
        .find(|e| e.id == lane.edge)
        .map(|e| e.to.clone())
        .ok_or_else(|| SimError::Invalid(format!("no edge {} in the net", lane.edge)))?;
    let (mut lo, mut hi) = ((f64::MAX, f64::MAX), (f64::MIN, f64::MIN));
    for &(x, y) in net.lanes.iter().flat_map(|l| &l.shape) {
        lo = (lo.0.min(x), lo.1.min(y));
        hi = (hi.0.max(x), hi.1.max(y));
    }
    let diagonal_m = (hi.0 - lo.0).hypot(hi.1 - lo.1);
    Ok((junction, diagonal_m.max(0.0) + 100.0))
}

/// The controlled-lane index of every vehicle id prefix the route file uses (`{movement}_{lane}`,
/// see `routes_xml`).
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

#[cfg(test)]
mod tests {
    use super::*;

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
