//! Lanes: their geometry and limits, the vehicles on them, their backlogs and the bookkeeping
//! the sensors read.

use std::collections::VecDeque;

use greentime_scenario::{LaneId, Scenario};

use crate::junction::{Sibling, siblings};
use crate::vehicle::{Pending, Vehicle};

#[derive(Debug, Clone, Default)]
pub(crate) struct LaneState {
    pub(crate) length_m: f64,
    /// An internal junction lane.
    pub(crate) internal: bool,
    pub(crate) speed_mps: f64,
    /// Vehicles whose front is on the lane, front first.
    pub(crate) vehicles: LaneQueue,
    /// Lanes that start at this lane's end (their last vehicles may still overhang it).
    pub(crate) successors: Vec<LaneId>,
    /// For an internal lane: the other internal lanes leaving the same incoming lane.
    pub(crate) siblings: Vec<Sibling>,
    /// Vehicles waiting to be inserted here, first come first served.
    pub(crate) backlog: VecDeque<Pending>,
    /// Vehicles whose front left this lane.
    pub(crate) crossed: u64,
    /// Halting vehicles on the lane after the last step (kept up to date as vehicles come and
    /// go, so that the readings need no second pass over the queue).
    pub(crate) halting: u32,
    /// Sum of the lane's vehicles' waiting times after the last step, s (whole seconds, so
    /// the running sum is exact whatever the order).
    pub(crate) waiting_sum_s: f64,
    /// Position of the lane's upstream detector (an induction loop), m from the lane's start.
    pub(crate) detector_m: Option<f64>,
    /// Whether a vehicle is over the detector after the last step.
    pub(crate) on_detector: bool,
    /// When the last vehicle's back left the detector, s (interpolated within the step).
    pub(crate) detector_left_s: f64,
}

/// The lanes of `scenario`'s net, empty, with their successors, siblings and detectors.
pub(crate) fn build_lanes(scenario: &Scenario) -> Vec<LaneState> {
    let net = &scenario.net;
    let mut lanes: Vec<LaneState> = net
        .lanes
        .iter()
        .map(|l| LaneState {
            length_m: l.length_m,
            internal: l.internal,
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
    lanes
}

/// The vehicles on a lane, front first, as one contiguous slice: a vector with a moving head,
/// so that the front vehicle leaves in O(1) and the plan reads neighbours by plain indexing.
#[derive(Debug, Clone, Default)]
pub(crate) struct LaneQueue {
    buf: Vec<Vehicle>,
    head: usize,
}

impl LaneQueue {
    pub(crate) fn as_slice(&self) -> &[Vehicle] {
        &self.buf[self.head..]
    }
    pub(crate) fn as_mut_slice(&mut self) -> &mut [Vehicle] {
        &mut self.buf[self.head..]
    }
    pub(crate) fn len(&self) -> usize {
        self.buf.len() - self.head
    }
    pub(crate) fn is_empty(&self) -> bool {
        self.buf.len() == self.head
    }
    pub(crate) fn front(&self) -> Option<&Vehicle> {
        self.buf.get(self.head)
    }
    pub(crate) fn back(&self) -> Option<&Vehicle> {
        self.as_slice().last()
    }
    pub(crate) fn pop_front(&mut self) -> Option<Vehicle> {
        let v = self.buf.get(self.head)?.clone();
        self.head += 1;
        if self.head == self.buf.len() {
            self.buf.clear();
            self.head = 0;
        }
        Some(v)
    }
    pub(crate) fn push_back(&mut self, v: Vehicle) {
        if self.head >= 32 && self.head * 2 >= self.buf.len() {
            self.buf.drain(..self.head);
            self.head = 0;
        }
        self.buf.push(v);
    }
    /// A queue of `vehicles`, front first.
    pub(crate) fn from_vec(vehicles: Vec<Vehicle>) -> LaneQueue {
        LaneQueue {
            buf: vehicles,
            head: 0,
        }
    }
    /// Inserts at position `at` from the front.
    pub(crate) fn insert(&mut self, at: usize, v: Vehicle) {
        self.buf.insert(self.head + at, v);
    }
}
