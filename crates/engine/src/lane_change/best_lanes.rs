//! Best lanes (`MSVehicle::updateBestLanes`): how far each lane of an edge lets a vehicle
//! follow its route, and how many lanes it is from the best one.

use greentime_scenario::LaneId;

use crate::engine::Engine;

/// One lane of an edge in the best-lanes table of a vehicle's route.
#[derive(Debug, Clone, Copy)]
pub(super) struct BestLane {
    /// How far the route can be driven from the lane's start without another change, m.
    pub(super) length_m: f64,
    /// Lanes to the best lane: negative to the right.
    pub(super) offset: i32,
    /// Brutto length of the vehicles on the lanes ahead along the continuation, m.
    pub(super) next_occupation_m: f64,
}

impl Engine {
    /// The best-lanes table of route `r` on its first edge (`MSVehicle::updateBestLanes`).
    pub(super) fn best_lanes(&self, lanes: &[LaneId], paths: &[u32]) -> Vec<BestLane> {
        let mut table: Vec<BestLane> = paths
            .iter()
            .enumerate()
            .map(|(k, &p)| {
                let lane_len = self.lanes[lanes[k]].length_m;
                let p = &self.paths[p as usize];
                if p.dead_end {
                    return BestLane {
                        length_m: lane_len,
                        offset: 0,
                        next_occupation_m: 0.0,
                    };
                }
                // the continuation counts the route's normal lanes, not the junction's
                let ahead = p.lanes.iter().skip(1).filter(|&&l| !self.lanes[l].internal);
                let length_m =
                    lane_len + ahead.clone().map(|&l| self.lanes[l].length_m).sum::<f64>();
                let next_occupation_m = ahead
                    .flat_map(|&l| self.lanes[l].vehicles.as_slice())
                    .map(|v| {
                        let t = self.type_of_any(v);
                        t.length_m + t.min_gap_m
                    })
                    .sum();
                BestLane {
                    length_m,
                    offset: 0,
                    next_occupation_m,
                }
            })
            .collect();
        let best_len = table.iter().map(|b| b.length_m).fold(0.0, f64::max);
        let first = table
            .iter()
            .position(|b| b.length_m == best_len)
            .unwrap_or(0);
        let last = table
            .iter()
            .rposition(|b| b.length_m == best_len)
            .unwrap_or(0);
        for (k, b) in table.iter_mut().enumerate() {
            if b.length_m < best_len {
                let to_first = first as i32 - k as i32;
                let to_last = last as i32 - k as i32;
                b.offset = if to_first.abs() <= to_last.abs() {
                    to_first
                } else {
                    to_last
                };
            }
        }
        table
    }
}
