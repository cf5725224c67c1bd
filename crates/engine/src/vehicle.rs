//! Vehicles: in the network, waiting to be inserted, and the lane paths they follow.

use std::cell::Cell;

use greentime_scenario::LaneId;

use crate::krauss::POSITION_EPS;

/// A lane path with the traffic-light link at its first junction.
#[derive(Debug, Clone)]
pub(crate) struct Path {
    pub(crate) lanes: Vec<LaneId>,
    /// (position in `lanes` of the lane before the link, link index).
    pub(crate) signal: Option<(usize, usize)>,
    /// With yielding links: the link from each lane to the next (one fewer than `lanes`).
    pub(crate) links: Vec<crate::right_of_way::LinkId>,
    /// The path ends on a lane from which the route goes on only after a lane change
    /// (`crate::lane_change`): a vehicle on it never arrives at its end, it stops there.
    pub(crate) dead_end: bool,
}

/// A vehicle waiting to be inserted: the draws made at its departure, kept until it enters.
#[derive(Debug, Clone)]
pub(crate) struct Pending {
    pub(crate) path: u32,
    pub(crate) speed_factor: f64,
    pub(crate) name: u32,
}

#[derive(Debug, Clone, Default)]
pub(crate) struct Vehicle {
    pub(crate) path: u32,
    /// Index of the vehicle's type in [`crate::engine::Engine`]'s types (0 with one type).
    pub(crate) vt: u16,
    /// Position of the current lane in the path.
    pub(crate) idx: u16,
    pub(crate) pos_m: f64,
    pub(crate) speed_mps: f64,
    pub(crate) speed_factor: f64,
    /// The front position past which the vehicle leaves its lane (the lane's length), or
    /// arrives (on the route's last lane: length − POSITION_EPS).
    pub(crate) leave_at_m: f64,
    /// The vehicle's speed limit on its current lane (the lane's, times the speed factor,
    /// within the type's maximum).
    pub(crate) limit_mps: f64,
    /// When the vehicle entered the junction (its first internal lane), s.
    pub(crate) entered_junction_s: u32,
    pub(crate) waiting_s: f64,
    pub(crate) co2_mg: f64,
    pub(crate) fuel_mg: f64,
    pub(crate) name: u32,
    /// The safe upper bound on the next speed planned this step (a cell, so that the plan
    /// writes it while it reads the whole network).
    pub(crate) v_plan: Cell<f64>,
}

/// [`Vehicle::leave_at_m`] on the last lane of a [`Path`] that is a dead end: never.
pub(crate) const NEVER_LEAVES_M: f64 = f64::INFINITY;

/// See [`Vehicle::leave_at_m`].
#[inline]
pub(crate) fn leave_at(lane_length_m: f64, last_lane: bool) -> f64 {
    if last_lane {
        lane_length_m - POSITION_EPS
    } else {
        lane_length_m
    }
}
