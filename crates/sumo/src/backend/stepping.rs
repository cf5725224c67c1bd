//! The signal state and the pipelined steps, and the end of a run.

use greentime_simulator::{RunTotals, SimError, StepStats};
use greentime_traci::constants::{CMD_SET_TL_VARIABLE, TL_RED_YELLOW_GREEN_STATE};
use greentime_traci::{Batch, Value};

use super::failure::read_tail;
use super::{SumoSim, traci};
use crate::locate::SumoError;
use crate::standalone::read_tripinfo_emissions;

/// Most step requests in flight at once.
const PIPELINE_DEPTH: u32 = 64;
impl SumoSim {
    /// One step: the pending signal state and the steps ahead sent, the replies up to this
    /// step's read, the readings taken from its subscription results.
    pub(super) fn advance(&mut self) -> Result<StepStats, SimError> {
        if self.conn.is_none() {
            return Err(SimError::Invalid("the SUMO connection is closed".into()));
        }
        match self.exchange_step() {
            Ok(()) => {
                let stats = self.read_step();
                self.time_s += 1;
                Ok(stats)
            }
            Err(e) => Err(self.fail(e)),
        }
    }

    /// Sends the signal state if it changed and the steps it is known to hold for, then reads
    /// the replies in order up to the next step's.
    fn exchange_step(&mut self) -> Result<(), SimError> {
        let conn = self.conn.as_mut().expect("checked by advance");
        if let Some(state) = self.pending_signal.take() {
            let mut set = Batch::with_known_ids(self.known.clone());
            set.set(
                CMD_SET_TL_VARIABLE,
                TL_RED_YELLOW_GREEN_STATE,
                &self.traffic_light,
                &Value::String(state),
            );
            self.in_flight.push_back(conn.send(&set).map_err(traci)?);
        }
        // pipeline the steps the signal is known to hold for, so that SUMO never waits for
        // a round trip in the middle of a green (see `Connection::send`)
        let wanted = self.held.clamp(1, PIPELINE_DEPTH);
        while self.steps_in_flight < wanted {
            let mut step = Batch::with_known_ids(self.known.clone());
            step.step(0.0);
            self.in_flight.push_back(conn.send(&step).map_err(traci)?);
            self.steps_in_flight += 1;
        }
        self.held = self.held.saturating_sub(1);
        // replies come in order: the signal's status, then this step's results
        loop {
            let in_flight = self.in_flight.pop_front().expect("a step was sent");
            let is_step = in_flight.is_step();
            for reply in conn.receive(in_flight).map_err(traci)? {
                reply.map_err(traci)?;
            }
            if is_step {
                self.steps_in_flight -= 1;
                break;
            }
        }
        Ok(())
    }

    /// Ends the run: the replies of steps sent ahead read, the connection closed, `sumo`
    /// waited for; the emission totals from its tripinfo.
    pub(super) fn finish_run(&mut self) -> Result<RunTotals, SimError> {
        let Some(mut conn) = self.conn.take() else {
            return Err(SimError::Invalid(
                "the SUMO connection is already closed".into(),
            ));
        };
        // steps sent ahead on a promise the caller did not use up: read their replies first
        while let Some(in_flight) = self.in_flight.pop_front() {
            if let Err(e) = conn.receive(in_flight) {
                return Err(self.fail(traci(e)));
            }
        }
        self.steps_in_flight = 0;
        if let Err(e) = conn.close() {
            return Err(self.fail(traci(e)));
        }
        let status = self
            .child
            .wait()
            .map_err(|e| SumoError::io("waiting for sumo", e))?;
        self.core = None; // the thread's CPUs back
        if !status.success() {
            return Err(SimError::Stopped {
                message: format!(
                    "sumo exited with {status}: {}",
                    read_tail(&self.dir.path().join("sumo.stderr"))
                ),
                cause: None,
            });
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
            return Err(SimError::Invalid(format!(
                "SUMO removed {} vehicles it could not insert at their departSpeed ahead of a red light (first: {}); under TraCI it does not wait for the program's green as it does standalone. Give those vehicles a departSpeed SUMO may lower (max, avg, random) or a departPos farther from the stop line",
                dropped.len(),
                first.trim()
            )));
        }
        // tripinfo is complete only once SUMO has exited
        let (arrived, co2_mg, fuel_mg) =
            read_tripinfo_emissions(&self.dir.path().join("tripinfo.xml"))?;
        Ok(RunTotals {
            arrived,
            co2_mg,
            fuel_mg,
        })
    }
}
