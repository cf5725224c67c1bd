//! Insertion: the departures (Poisson flows or a fixed list) queue into per-lane backlogs, and
//! each step the front vehicle of each lane's backlog enters if there is room.

use std::collections::HashMap;

use greentime_scenario::{ArrivalStream, LaneId, Scenario};
use rand_distr::{Distribution, Normal};

use crate::engine::{Departures, Engine};
use crate::krauss::{HALTING_SPEED_MPS, Krauss, MinMax2, POSITION_EPS};
use crate::vehicle::{Path, Pending, Vehicle, leave_at};

impl Engine {
    /// Registers the paths of `departures` and queues them: a Poisson demand as an arrival
    /// stream seeded from `seed`, a fixed list in order of departure.
    pub(crate) fn add_departures(
        &mut self,
        scenario: &Scenario,
        departures: Departures,
        seed: u64,
    ) {
        let mut path_ids: HashMap<Vec<LaneId>, u32> = HashMap::new();
        match departures {
            Departures::Poisson(demand) => {
                self.flow_path = demand
                    .flows
                    .iter()
                    .map(|f| self.path_id(&mut path_ids, scenario, &f.path))
                    .collect();
                self.arrivals = Some(ArrivalStream::new(demand, seed));
            }
            Departures::Explicit(mut list) => {
                list.sort_by_key(|d| d.time_s);
                for d in list {
                    let path = self.path_id(&mut path_ids, scenario, &d.path);
                    let speed_factor = d.speed_factor.unwrap_or_else(|| self.draw_speed_factor());
                    self.names.push(d.name);
                    let name = (self.names.len() - 1) as u32;
                    self.explicit.push_back((
                        d.time_s,
                        Pending {
                            path,
                            speed_factor,
                            name,
                        },
                    ));
                }
            }
            Departures::Routes(real) => self.add_route_departures(scenario, real),
        }
        self.entry_lanes = self.paths.iter().map(|p| p.lanes[0]).collect();
        self.entry_lanes.sort_unstable();
        self.entry_lanes.dedup();
    }

    /// The id of the path `lanes`, registered on first sight with the controlled traffic light's
    /// link on it (none for a path that does not cross the light).
    pub(crate) fn path_id(
        &mut self,
        path_ids: &mut HashMap<Vec<LaneId>, u32>,
        scenario: &Scenario,
        lanes: &[LaneId],
    ) -> u32 {
        *path_ids.entry(lanes.to_vec()).or_insert_with(|| {
            // the controlled light's link on the path (the first one: a path crosses it once)
            let signal = lanes.windows(2).enumerate().find_map(|(at, w)| {
                scenario
                    .net
                    .connections
                    .iter()
                    .find(|c| c.from == w[0] && c.via.unwrap_or(c.to) == w[1])
                    .and_then(|c| c.tl.as_ref())
                    .filter(|(tl, _)| *tl == scenario.traffic_light)
                    .map(|(_, ix)| (at, *ix))
            });
            let links = self.right_of_way.as_ref().map_or_else(Vec::new, |row| {
                lanes
                    .windows(2)
                    .map(|w| row.link(w[0], w[1]).expect("paths follow the net's links"))
                    .collect()
            });
            self.paths.push(Path {
                lanes: lanes.to_vec(),
                signal,
                links,
                dead_end: false,
            });
            (self.paths.len() - 1) as u32
        })
    }

    /// Speed factor ~ N(1, dev) truncated to [0.2, 2] by redrawing, rounded to 4 decimals (SUMO).
    fn draw_speed_factor(&mut self) -> f64 {
        let dev = self.vtype.speed_dev;
        if dev <= 0.0 {
            return 1.0;
        }
        let normal = Normal::new(1.0, dev).expect("finite deviation");
        loop {
            let x: f64 = normal.sample(&mut self.rng_speed);
            if (0.2..=2.0).contains(&x) {
                return (x * 10_000.0).round() / 10_000.0;
            }
        }
    }

    /// Queues this step's arrivals into the lane backlogs.
    pub(crate) fn generate(&mut self, t: u32) {
        if let Some(stream) = &mut self.arrivals {
            self.arriving.clear();
            stream.arrivals_at(t, &mut self.arriving);
            for i in 0..self.arriving.len() {
                let path = self.flow_path[self.arriving[i]];
                self.generated += 1;
                let speed_factor = self.draw_speed_factor();
                let lane = self.paths[path as usize].lanes[0];
                let name = self.generated;
                self.backlogged += 1;
                self.lanes[lane].backlog.push_back(Pending {
                    path,
                    speed_factor,
                    name,
                });
            }
        }
        while self.explicit.front().is_some_and(|(time, _)| *time <= t) {
            let (_, p) = self.explicit.pop_front().expect("checked");
            let lane = self.paths[p.path as usize].lanes[0];
            self.backlogged += 1;
            self.lanes[lane].backlog.push_back(p);
        }
    }

    /// Inserts at most one backlogged vehicle per lane; returns (departed, of them halting).
    pub(crate) fn insert(&mut self) -> (u32, u32) {
        let t = self.vtype;
        let (mut departed, mut halting) = (0, 0);
        if self.backlogged == 0 {
            return (departed, halting);
        }
        let depart_pos = t.length_m + POSITION_EPS;
        for &lane in &self.entry_lanes {
            let Some(p) = self.lanes[lane].backlog.front() else {
                continue;
            };
            let limit_mps = self.lane_limit(lane, p.speed_factor);
            let mut speed = limit_mps;
            if let Some(leader) = self.lanes[lane].vehicles.back() {
                let gap = leader.pos_m - t.length_m - depart_pos - t.min_gap_m;
                if gap < 0.0 {
                    continue;
                }
                speed = speed.min2(t.insertion_follow(gap, leader.speed_mps));
            }
            let p = self.lanes[lane].backlog.pop_front().expect("checked");
            self.backlogged -= 1;
            let last_lane = self.paths[p.path as usize].lanes.len() == 1;
            let l = &mut self.lanes[lane];
            let leave_at_m = leave_at(l.length_m, last_lane);
            l.halting += u32::from(speed < HALTING_SPEED_MPS);
            l.vehicles.push_back(Vehicle {
                path: p.path,
                idx: 0,
                leave_at_m,
                pos_m: depart_pos,
                speed_mps: speed,
                speed_factor: p.speed_factor,
                limit_mps,
                name: p.name,
                ..Vehicle::default()
            });
            departed += 1;
            if speed < HALTING_SPEED_MPS {
                halting += 1;
            }
        }
        (departed, halting)
    }
}
