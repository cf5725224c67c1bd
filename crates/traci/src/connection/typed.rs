//! Typed getters of the variables greentime reads, and the guarded traffic-light setter.

use super::Connection;
use super::exchange::to_ms;
use crate::batch::check_tls_state;
use crate::codec::Value;
use crate::constants::*;
use crate::error::{Result, TraciError};

impl Connection {
    fn get_f64(&mut self, cmd: u8, var: u8, id: &str) -> Result<f64> {
        let v = self.get(cmd, var, id, &[])?;
        v.as_f64().ok_or_else(|| wrong_type("double", &v))
    }

    fn get_i32(&mut self, cmd: u8, var: u8, id: &str) -> Result<i32> {
        let v = self.get(cmd, var, id, &[])?;
        v.as_i32().ok_or_else(|| wrong_type("int", &v))
    }

    fn get_string(&mut self, cmd: u8, var: u8, id: &str) -> Result<String> {
        match self.get(cmd, var, id, &[])? {
            Value::String(s) => Ok(s),
            v => Err(wrong_type("string", &v)),
        }
    }

    fn get_string_list(&mut self, cmd: u8, var: u8, id: &str) -> Result<Vec<String>> {
        match self.get(cmd, var, id, &[])? {
            Value::StringList(l) => Ok(l),
            v => Err(wrong_type("stringlist", &v)),
        }
    }

    /// Current simulation time in s (0xAB/0x66); also updates the tracked clock.
    pub fn simulation_time(&mut self) -> Result<f64> {
        let t = self.get_f64(CMD_GET_SIM_VARIABLE, VAR_TIME, "")?;
        if let Some(clock) = self.clock.as_mut() {
            clock.time_ms = to_ms(t);
        }
        Ok(t)
    }

    /// Vehicles running or still to be inserted (0x7D).
    pub fn min_expected_number(&mut self) -> Result<i32> {
        self.get_i32(CMD_GET_SIM_VARIABLE, VAR_MIN_EXPECTED_VEHICLES, "")
    }

    /// Halting vehicles on a lane in the last step (0xA3/0x14).
    pub fn lane_halting_number(&mut self, lane: &str) -> Result<i32> {
        self.get_i32(
            CMD_GET_LANE_VARIABLE,
            LAST_STEP_VEHICLE_HALTING_NUMBER,
            lane,
        )
    }

    /// Summed waiting time of the vehicles on a lane, s (0xA3/0x7A).
    pub fn lane_waiting_time(&mut self, lane: &str) -> Result<f64> {
        self.get_f64(CMD_GET_LANE_VARIABLE, VAR_WAITING_TIME, lane)
    }

    /// Vehicles on a lane in the last step (0xA3/0x10).
    pub fn lane_vehicle_number(&mut self, lane: &str) -> Result<i32> {
        self.get_i32(CMD_GET_LANE_VARIABLE, LAST_STEP_VEHICLE_NUMBER, lane)
    }

    /// Ids of the vehicles on a lane in the last step (0xA3/0x12).
    pub fn lane_vehicle_ids(&mut self, lane: &str) -> Result<Vec<String>> {
        self.get_string_list(CMD_GET_LANE_VARIABLE, LAST_STEP_VEHICLE_ID_LIST, lane)
    }

    /// The red/yellow/green state of a traffic light (0xA2/0x20).
    pub fn red_yellow_green_state(&mut self, tls: &str) -> Result<String> {
        let state = self.get_string(CMD_GET_TL_VARIABLE, TL_RED_YELLOW_GREEN_STATE, tls)?;
        self.tls_state_len.insert(tls.to_owned(), state.len());
        Ok(state)
    }

    /// Sets the red/yellow/green state of a traffic light (0xC2/0x20; SUMO switches the light
    /// to its "online" program).
    ///
    /// Refuses a state whose length differs from the light's signal count (SUMO aborts on a
    /// mismatch); the count is read from SUMO once per light.
    pub fn set_red_yellow_green_state(&mut self, tls: &str, state: &str) -> Result<()> {
        check_tls_state(state).map_err(TraciError::Refused)?;
        let expected = match self.tls_state_len.get(tls) {
            Some(&n) => n,
            None => self.red_yellow_green_state(tls)?.len(),
        };
        if state.len() != expected {
            return Err(TraciError::Refused(format!(
                "state '{state}' has {} signals but traffic light '{tls}' has {expected}; SUMO \
                 aborts on a mismatch",
                state.len()
            )));
        }
        self.set(
            CMD_SET_TL_VARIABLE,
            TL_RED_YELLOW_GREEN_STATE,
            tls,
            &Value::String(state.to_owned()),
        )
    }

    /// The lanes controlled by a traffic light, one per signal index (0xA2/0x26).
    pub fn controlled_lanes(&mut self, tls: &str) -> Result<Vec<String>> {
        self.get_string_list(CMD_GET_TL_VARIABLE, TL_CONTROLLED_LANES, tls)
    }

    /// Speed of a vehicle, m/s (0xA4/0x40).
    pub fn vehicle_speed(&mut self, vehicle: &str) -> Result<f64> {
        self.get_f64(CMD_GET_VEHICLE_VARIABLE, VAR_SPEED, vehicle)
    }
}

fn wrong_type(want: &str, got: &Value) -> TraciError {
    TraciError::protocol(format!("expected a {want}, got a {}", got.type_name()))
}
