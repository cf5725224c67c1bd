//! Movement (SUMO's `executeMove`): every vehicle dawdles and moves by its planned bound, the
//! lanes keep their sensors' bookkeeping (halting, waiting, detector) up to date on the way, and
//! vehicles whose front passed their lane's end move on to the next lane of their path or arrive.

use greentime_scenario::LaneId;
use rand::RngExt;
use rand_pcg::Pcg64Mcg;

use crate::emissions::{STANDING_MG_PER_S, co2_fuel_mg_per_s};
use crate::engine::{Engine, TypeData};
use crate::krauss::{HALTING_SPEED_MPS, Krauss, SPEED_SNAP_MPS, VehicleType};
use crate::vehicle::{Vehicle, leave_at};

/// What moving a lane's vehicles leaves in the lane's bookkeeping.
struct LaneMoved {
    halting: u32,
    waiting_s: f64,
    on_detector: bool,
    detector_left_s: f64,
}

/// What may change a vehicle's next speed after it dawdled: lane changing's advices
/// (`crate::lane_change::LaneChanging`), or nothing ([`NoPatch`]).
pub(crate) trait SpeedPatch {
    /// The next speed of vehicle `name` from its dawdled speed `wanted`, within its bounds.
    fn patch(&self, name: u32, v_min: f64, wanted: f64, v_max: f64) -> f64;
}

/// No lane changing: the dawdled speed stands.
pub(crate) struct NoPatch;

impl SpeedPatch for NoPatch {
    #[inline(always)]
    fn patch(&self, _: u32, _: f64, wanted: f64, _: f64) -> f64 {
        wanted
    }
}

/// Dawdles and moves a lane's vehicles by their planned bounds (the draws in queue order),
/// adds their emissions, and counts halting vehicles; with `WAITING` also their waiting times,
/// with `DETECTOR` the induction loop at `detector_m`. Without `MIXED` every vehicle is of type
/// `t`, a passenger car; with it, each of its own type in `types`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn move_vehicles<const WAITING: bool, const DETECTOR: bool, const MIXED: bool, P: SpeedPatch>(
    t: VehicleType,
    types: &[TypeData],
    vehicles: &mut [Vehicle],
    rng_dawdle: &mut Pcg64Mcg,
    detector_m: f64,
    step_start_s: f64,
    detector_left_s: f64,
    patch: &P,
) -> LaneMoved {
    let mut out = LaneMoved {
        halting: 0,
        waiting_s: 0.0,
        on_detector: false,
        detector_left_s,
    };
    for veh in vehicles {
        // (the types are looked up only with a type per vehicle)
        let ty = MIXED.then(|| &types[veh.vt as usize]);
        let t = ty.map_or(t, |ty| ty.params);
        let wait_accel = 0.5 * t.accel_mps2;
        let v_pos = veh.v_plan.get();
        let (v_next, (co2, fuel)) = if v_pos == 0.0 && veh.speed_mps == 0.0 {
            // stays standing whatever the dawdle draw (so none is drawn), idling
            (0.0, ty.map_or(STANDING_MG_PER_S, |ty| ty.standing_mg_per_s))
        } else {
            let r = if t.sigma > 0.0 {
                rng_dawdle.random::<f64>()
            } else {
                0.0
            };
            let (v_min, wanted, v_max) = t.finalize_parts(veh.speed_mps, v_pos, r);
            let v_next = patch.patch(veh.name, v_min, wanted, v_max);
            // SUMO snaps speeds below NUMERICAL_EPS_SPEED to a standstill
            let v_next = if v_next < SPEED_SNAP_MPS { 0.0 } else { v_next };
            let accel = v_next - veh.speed_mps;
            let rates = match ty {
                Some(ty) => ty.emitter.rates_mg_per_s(v_next, accel),
                None => co2_fuel_mg_per_s(v_next, accel),
            };
            (v_next, rates)
        };
        let accel = v_next - veh.speed_mps;
        veh.speed_mps = v_next;
        if DETECTOR {
            // an induction loop: occupied while front >= at >= back; the back's crossing time
            // is interpolated at the step's constant speed
            let at_m = detector_m;
            let (back_old, back_new) = (veh.pos_m - t.length_m, veh.pos_m + v_next - t.length_m);
            if veh.pos_m + v_next >= at_m && back_new <= at_m {
                out.on_detector = true;
            } else if back_old <= at_m && back_new > at_m {
                out.detector_left_s = out
                    .detector_left_s
                    .max(step_start_s + (at_m - back_old) / v_next);
            }
        }
        veh.pos_m += v_next;
        veh.co2_mg += co2;
        veh.fuel_mg += fuel;
        if WAITING {
            veh.waiting_s = if v_next <= HALTING_SPEED_MPS && accel <= wait_accel {
                veh.waiting_s + 1.0
            } else {
                0.0
            };
            out.waiting_s += veh.waiting_s;
        }
        out.halting += u32::from(v_next < HALTING_SPEED_MPS);
    }
    out
}

/// What moving every vehicle did, network-wide.
pub(crate) struct Moved {
    /// Vehicles halting in the network after the move.
    pub(crate) halting: u32,
    /// Vehicles that reached the end of their route.
    pub(crate) arrived: u32,
}

impl Engine {
    /// Dawdles and moves every vehicle (the dawdle draws in lane order), then hands vehicles on
    /// to their next lane or lets them arrive.
    #[inline(always)]
    pub(crate) fn move_all(&mut self) -> Moved {
        match self.lane_changing.take() {
            None => self.move_all_with(&NoPatch),
            Some(lc) => {
                let moved = self.move_all_changing(&lc);
                self.lane_changing = Some(lc);
                moved
            }
        }
    }

    /// [`Engine::move_all`] with lane changing's advices (kept out of the step's inlined code).
    #[inline(never)]
    fn move_all_changing(&mut self, lc: &crate::lane_change::LaneChanging) -> Moved {
        self.move_all_with(lc)
    }

    #[inline(always)]
    fn move_all_with<P: SpeedPatch>(&mut self, patch: &P) -> Moved {
        let t = self.vtype;
        let mut halting = 0u32;
        let mut arrived = 0u32;
        let step_start_s = f64::from(self.time_s);
        let (waiting, detectors) = (self.sensors.waiting, self.sensors.detectors);
        for lane in 0..self.lanes.len() {
            let l = &mut self.lanes[lane];
            l.on_detector = false;
            if l.vehicles.is_empty() {
                continue; // most lanes are empty most of the time
            }
            let vehicles = l.vehicles.as_mut_slice();
            let (rng, left_s) = (&mut self.rng_dawdle, l.detector_left_s);
            // the readings asked for are fixed for the run: one loop for each combination
            // keeps their tests out of the loop
            let types = &self.types;
            macro_rules! move_with {
                ($waiting:literal, $detector:literal, $mixed:literal, $at_m:expr) => {
                    move_vehicles::<$waiting, $detector, $mixed, P>(
                        t,
                        types,
                        vehicles,
                        rng,
                        $at_m,
                        step_start_s,
                        left_s,
                        patch,
                    )
                };
            }
            let moved = match (waiting, l.detector_m.filter(|_| detectors), self.mixed) {
                (true, Some(at_m), false) => move_with!(true, true, false, at_m),
                (true, None, false) => move_with!(true, false, false, 0.0),
                (false, Some(at_m), false) => move_with!(false, true, false, at_m),
                (false, None, false) => move_with!(false, false, false, 0.0),
                (true, Some(at_m), true) => move_with!(true, true, true, at_m),
                (true, None, true) => move_with!(true, false, true, 0.0),
                (false, Some(at_m), true) => move_with!(false, true, true, at_m),
                (false, None, true) => move_with!(false, false, true, 0.0),
            };
            halting += moved.halting;
            l.on_detector = moved.on_detector;
            l.detector_left_s = moved.detector_left_s;
            l.halting = moved.halting;
            l.waiting_sum_s = moved.waiting_s;
            let (lane_arrived, arrived_halting) = self.hand_over(lane);
            arrived += lane_arrived;
            halting -= arrived_halting;
        }
        self.place_transfers();
        Moved { halting, arrived }
    }

    /// Takes the vehicles whose front passed `lane`'s end off it (front first, so their order is
    /// kept): those past their route's end arrive, the others wait in `transfers` for their next
    /// lane. Returns (arrived, of them halting).
    #[inline(always)]
    fn hand_over(&mut self, lane: LaneId) -> (u32, u32) {
        let (mut arrived, mut arrived_halting) = (0, 0);
        while self.lanes[lane]
            .vehicles
            .front()
            .is_some_and(|v| v.pos_m > v.leave_at_m)
        {
            let l = &mut self.lanes[lane];
            let mut veh = l.vehicles.pop_front().expect("checked");
            let veh_halting = veh.speed_mps < HALTING_SPEED_MPS;
            l.halting -= u32::from(veh_halting);
            l.waiting_sum_s -= veh.waiting_s;
            let path = &self.paths[veh.path as usize];
            let last = path.lanes.len() - 1;
            let mut idx = veh.idx as usize;
            if idx < last {
                self.lanes[lane].crossed += 1;
            }
            while idx < last && veh.pos_m > self.lanes[path.lanes[idx]].length_m {
                veh.pos_m -= self.lanes[path.lanes[idx]].length_m;
                idx += 1;
            }
            if veh.idx == 0 && idx > 0 {
                veh.entered_junction_s = self.time_s;
            }
            if self.yielding {
                self.note_junction_entry(&veh, veh.idx as usize, idx);
            }
            veh.idx = idx as u16;
            veh.leave_at_m = leave_at(self.lanes[path.lanes[idx]].length_m, idx == last);
            veh.limit_mps = self.vehicle_limit(path.lanes[idx], &veh);
            if veh.pos_m > veh.leave_at_m {
                // arrived: the front passed the end of the route (SUMO: pos > length − POSITION_EPS)
                arrived += 1;
                arrived_halting += u32::from(veh_halting);
                self.emissions.arrived += 1;
                self.emissions.co2_mg += veh.co2_mg;
                self.emissions.fuel_mg += veh.fuel_mg;
            } else {
                self.transfers.push((veh, path.lanes[idx]));
            }
        }
        (arrived, arrived_halting)
    }

    /// Puts the handed-over vehicles on their new lanes, by position. They wait until every lane
    /// has moved, so that none moves twice in a step.
    #[inline(always)]
    fn place_transfers(&mut self) {
        let mut transfers = std::mem::take(&mut self.transfers);
        for (veh, lane) in transfers.drain(..) {
            let l = &mut self.lanes[lane];
            l.halting += u32::from(veh.speed_mps < HALTING_SPEED_MPS);
            l.waiting_sum_s += veh.waiting_s;
            let list = &mut l.vehicles;
            let mut at = list.len();
            while at > 0 && list.as_slice()[at - 1].pos_m < veh.pos_m {
                at -= 1;
            }
            list.insert(at, veh);
        }
        self.transfers = transfers;
    }
}
