//! A step's statistics and per-lane readings, from the subscription results SUMO sent after it.

use greentime_simulator::{HALTING_SPEED_MPS, StepStats, approach_bin};
use greentime_traci::Value;
use greentime_traci::constants::{
    LAST_STEP_TIME_SINCE_DETECTION, LAST_STEP_VEHICLE_HALTING_NUMBER, LAST_STEP_VEHICLE_NUMBER,
    RESPONSE_SUBSCRIBE_EDGE_VARIABLE, RESPONSE_SUBSCRIBE_INDUCTIONLOOP_VARIABLE,
    RESPONSE_SUBSCRIBE_JUNCTION_CONTEXT, RESPONSE_SUBSCRIBE_LANE_VARIABLE,
    RESPONSE_SUBSCRIBE_SIM_VARIABLE, VAR_ARRIVED_VEHICLES_NUMBER, VAR_DEPARTED_VEHICLES_IDS,
    VAR_DEPARTED_VEHICLES_NUMBER, VAR_LANE_ID, VAR_LANEPOSITION, VAR_SPEED, VAR_WAITING_TIME,
};

use super::SumoSim;
use crate::export::DETECTOR_PREFIX;

impl SumoSim {
    /// The network's statistics of the step just made, with the readings updated.
    pub(super) fn read_step(&mut self) -> StepStats {
        let results = self
            .conn
            .as_ref()
            .expect("read after a step")
            .subscription_results();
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
        if self.sensors.approach {
            for reading in &mut self.readings {
                reading.approach_moving = Default::default();
            }
        }
        for r in results {
            if r.domain_response == RESPONSE_SUBSCRIBE_JUNCTION_CONTEXT {
                // one vehicle of the net: counted where its front is, if moving
                let lane = r.get(VAR_LANE_ID).and_then(Value::as_str);
                let i = lane.and_then(|l| self.lane_index.get(l)).copied();
                if let (Some(i), Some(pos_m), Some(speed)) =
                    (i, r.f64(VAR_LANEPOSITION), r.f64(VAR_SPEED))
                    && speed >= HALTING_SPEED_MPS
                {
                    let bin = approach_bin(self.controlled_length_m[i] - pos_m);
                    self.readings[i].approach_moving[bin] += 1;
                }
                continue;
            }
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
        stats
    }
}
