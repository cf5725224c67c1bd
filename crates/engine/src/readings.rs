//! The readings a controller sees: copied from the lanes' bookkeeping once a step is done.

use greentime_simulator::{LaneReading, Sensors, approach_bin};

use crate::engine::Engine;
use crate::krauss::HALTING_SPEED_MPS;

/// The readings of `n` controlled lanes before the first step: the ones not asked for are NaN
/// (and stay so), so that a controller reading them sees it was not given them.
pub(crate) fn initial_readings(n: usize, sensors: Sensors) -> Vec<LaneReading> {
    vec![
        LaneReading {
            waiting_s: if sensors.waiting { 0.0 } else { f64::NAN },
            since_detection_s: if sensors.detectors { 0.0 } else { f64::NAN },
            ..LaneReading::default()
        };
        n
    ]
}

impl Engine {
    /// Copies the lanes' counts into the readings of the controlled and outgoing lanes (after
    /// the insertions, which count too).
    #[inline(always)]
    pub(crate) fn publish_readings(&mut self) {
        let (waiting, detectors, approach) = (
            self.sensors.waiting,
            self.sensors.detectors,
            self.sensors.approach,
        );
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
            if approach {
                r.approach_moving = Default::default();
                for v in l.vehicles.as_slice() {
                    // the SUMO backend bins each vehicle's lane position and speed alike
                    if v.speed_mps >= HALTING_SPEED_MPS {
                        r.approach_moving[approach_bin(l.length_m - v.pos_m)] += 1;
                    }
                }
            }
        }
        for (r, &lane) in self.outgoing_readings.iter_mut().zip(&self.outgoing) {
            r.vehicles = self.lanes[lane].vehicles.len() as u32;
        }
    }
}
