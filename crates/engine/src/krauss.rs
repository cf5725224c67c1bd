//! SUMO's Krauss car-following model with the semi-implicit Euler update and dt = 1 s
//! (`MSCFModel.cpp`, `MSCFModel_Krauss.cpp`); the formulas are written out in `docs/sumo-model.md`.

pub use greentime_scenario::VehicleType;

/// SUMO's `MIN2`/`MAX2` (`a < b ? a : b`): one instruction each, unlike `f64::min`, which also
/// handles NaN (no NaN reaches the model).
pub trait MinMax2 {
    /// The smaller of the two (`other` when they compare equal or unordered).
    fn min2(self, other: Self) -> Self;
    /// The larger of the two (`other` when they compare equal or unordered).
    fn max2(self, other: Self) -> Self;
}

impl MinMax2 for f64 {
    #[inline(always)]
    fn min2(self, other: f64) -> f64 {
        if self < other { self } else { other }
    }
    #[inline(always)]
    fn max2(self, other: f64) -> f64 {
        if self > other { self } else { other }
    }
}

/// SUMO's `NUMERICAL_EPS`.
pub const EPS: f64 = 0.001;
/// SUMO's `NUMERICAL_EPS_SPEED`: planned speeds below it become a standstill.
pub const SPEED_SNAP_MPS: f64 = 1e-4;
/// SUMO's `POSITION_EPS`.
pub const POSITION_EPS: f64 = 0.1;
/// Halting threshold, m/s (strict `<` for halting, `<=` for waiting time).
pub const HALTING_SPEED_MPS: f64 = 0.1;

/// Distance needed to stop from `v` braking with `b` every step, after `headway_s` at `v`.
#[inline]
pub fn brake_gap(v: f64, b: f64, headway_s: f64) -> f64 {
    let n = (v / b).floor();
    n * v - b * n * (n + 1.0) / 2.0 + v * headway_s
}

/// Highest speed from which the vehicle can stop within `gap` (`maximumSafeStopSpeedEuler`).
#[inline]
pub fn v_stop(gap: f64, b: f64, headway_s: f64) -> f64 {
    let g = gap - EPS;
    if g < 0.0 {
        return 0.0;
    }
    let h = headway_s;
    if g < b * h {
        // n = 0: the formula below reduces to g / h (exactly, in floating point too); this is
        // the case of every vehicle closing up in a queue
        return g / h;
    }
    let n = (0.5 - (h - 0.5 * (1.0 + 4.0 * ((2.0 * g / b - h) + h * h)).sqrt())).floor();
    let d = 0.5 * n * (n - 1.0) * b + n * b * h;
    n * b + (g - d) / (n + h)
}

/// Cheap bounds that let the engine skip a leader or a stop line that cannot bind (before the
/// square roots and divisions of the exact rules), for one vehicle type: deceleration `b`,
/// reaction time `tau`. Their constants are folded once; each keeps a slack of 1e-9 m, far
/// above the rounding of the few operations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    half_inv_b: f64,
    tau_offset: f64,
    stop_slack: f64,
    brake_slack: f64,
}

impl Bounds {
    /// The bounds for deceleration `b`, m/s², and reaction time `tau`, s.
    pub fn new(b: f64, tau: f64) -> Bounds {
        Bounds {
            half_inv_b: 0.5 / b,
            tau_offset: tau - 0.5,
            stop_slack: EPS + b * 0.125 + 1e-9,
            brake_slack: b * 0.125 + 1e-9,
        }
    }

    /// An upper bound on the gap that `v_stop(gap, b, tau)` needs to return at least `x`.
    ///
    /// `v_stop` maps the gaps [d(n), d(n+1)] linearly onto the speeds [nb, (n+1)b], with
    /// d(n) = n(n−1)b/2 + nb·tau, the chord of the convex d(x) = x²/2b − x/2 + x·tau; a chord
    /// of a quadratic exceeds it by at most b/8. So gap ≥ EPS + d(x) + b/8 guarantees
    /// v_stop ≥ x.
    #[inline]
    pub fn stop_gap(&self, x: f64) -> f64 {
        x * (x * self.half_inv_b + self.tau_offset) + self.stop_slack
    }

    /// [`Bounds::stop_gap`] for `v_stop(gap, b, 1)` (a stop line's `stopSpeed`).
    #[inline]
    pub fn stop_gap_1s(&self, x: f64) -> f64 {
        x * (x * self.half_inv_b + 0.5) + self.stop_slack
    }

    /// An upper bound on `brake_gap(v, b, tau)`: the chord exceeds v²/2b − v/2 by at most b/8.
    #[inline]
    pub fn brake_gap_upper(&self, v: f64) -> f64 {
        v * (v * self.half_inv_b + self.tau_offset) + self.brake_slack
    }

    /// A lower bound on `brake_gap(v, b, 0)`: the piecewise-linear brake gap is a chord of the
    /// convex v²/2b − v/2 and so lies above it.
    #[inline]
    pub fn brake_gap_lower(&self, v: f64) -> f64 {
        (v * (v * self.half_inv_b - 0.5)).max2(0.0)
    }

    /// [`Bounds::brake_gap_lower`] for a leader whose apparent deceleration `b_leader` enters
    /// the brake gap as max(b, b_leader): `half_inv_leader` = 0.5 / b_leader.
    #[inline]
    pub fn brake_gap_lower_behind(&self, v: f64, half_inv_leader: f64) -> f64 {
        (v * (v * self.half_inv_b.min2(half_inv_leader) - 0.5)).max2(0.0)
    }
}

/// Deceleration needed to avoid a collision (`calculateEmergencyDeceleration`).
#[inline]
pub(crate) fn emergency_decel(gap: f64, v: f64, v_leader: f64, b_leader: f64) -> f64 {
    if gap <= 0.0 {
        return f64::INFINITY;
    }
    let b1 = 0.5 * v * v / (gap + 0.5 * v_leader * v_leader / b_leader);
    if b1 <= b_leader {
        b1
    } else {
        0.5 * (v * v - v_leader * v_leader) / gap
    }
}

/// The Krauss model's speed rules, on a vehicle type's parameters.
pub trait Krauss {
    /// `maximumSafeFollowSpeed`: the safe speed behind a leader at `gap` driving `v_leader`.
    fn safe_follow(&self, gap: f64, v: f64, v_leader: f64, b_leader: f64) -> f64;
    /// Krauss `followSpeed`.
    fn follow_speed(&self, gap: f64, v: f64, v_leader: f64) -> f64;
    /// Krauss `stopSpeed`: the speed to stop within `gap`.
    fn stop_speed(&self, gap: f64, v: f64) -> f64;
    /// `maxNextSpeed`: accelerate with `a` up to the type's maximum speed.
    fn max_next_speed(&self, v: f64) -> f64;
    /// `freeSpeed`: the speed that reaches `target` after `dist` metres braking with `b`.
    fn free_speed(&self, dist: f64, target: f64) -> f64;
    /// Safe insertion speed behind a leader of this type at `gap` driving `v_leader`.
    fn insertion_follow(&self, gap: f64, v_leader: f64) -> f64;
    /// [`Krauss::insertion_follow`] behind a leader of apparent deceleration `b_leader`.
    fn insertion_follow_behind(&self, gap: f64, v_leader: f64, b_leader: f64) -> f64;
    /// `finalizeSpeed` + Krauss dawdling: from the safe upper bound `v_pos` to the next speed.
    /// `r` is a uniform draw in [0, 1).
    fn finalize(&self, v: f64, v_pos: f64, r: f64) -> f64;
    /// [`Krauss::finalize`] before the snap to a standstill, as (the lowest next speed, the
    /// dawdled speed, the highest), for lane changing's speed advices to act on.
    fn finalize_parts(&self, v: f64, v_pos: f64, r: f64) -> (f64, f64, f64);
}

impl Krauss for VehicleType {
    #[inline]
    fn safe_follow(&self, gap: f64, v: f64, v_leader: f64, b_leader: f64) -> f64 {
        let b = self.decel_mps2;
        let mut x = if gap >= 0.0 {
            v_stop(
                gap + brake_gap(v_leader, b.max2(b_leader), 0.0),
                b,
                self.tau_s,
            )
        } else {
            (v - self.emergency_decel_mps2).max2(0.0)
        };
        if v - x > b + EPS {
            let e = (1.2 * emergency_decel(gap, v, v_leader, b_leader))
                .max2(b)
                .min2(v - x);
            x = (v - e).max2(0.0);
        }
        x
    }

    #[inline]
    fn follow_speed(&self, gap: f64, v: f64, v_leader: f64) -> f64 {
        self.safe_follow(gap, v, v_leader, self.apparent_decel_mps2)
            .min2(self.max_next_speed(v))
    }

    #[inline]
    fn stop_speed(&self, gap: f64, v: f64) -> f64 {
        let b = self.decel_mps2;
        let mut x = v_stop(gap, b, 1.0);
        if v - x > b + EPS {
            let e = (1.2 * emergency_decel(gap, v, 0.0, 1.0))
                .max2(b)
                .min2(v - x);
            x = (v - e).max2(0.0);
        }
        x.min2(self.max_next_speed(v))
    }

    #[inline]
    fn max_next_speed(&self, v: f64) -> f64 {
        (v + self.accel_mps2).min2(self.max_speed_mps)
    }

    #[inline]
    fn free_speed(&self, dist: f64, target: f64) -> f64 {
        if dist < target {
            return target;
        }
        let b = self.decel_mps2;
        let y = ((((b + 2.0 * target) * (b + 2.0 * target) + 8.0 * b * dist).sqrt() - b) * 0.5
            - target)
            / b;
        let y = y.max2(0.0);
        let y_full = y.floor();
        let exact = (y_full * y_full + y_full) * 0.5 * b
            + y_full * target
            + if y > y_full { target } else { 0.0 };
        (dist - exact).max2(0.0) / (y_full + 1.0) + y_full * b + target
    }

    #[inline]
    fn insertion_follow(&self, gap: f64, v_leader: f64) -> f64 {
        self.insertion_follow_behind(gap, v_leader, self.apparent_decel_mps2)
    }

    #[inline]
    fn insertion_follow_behind(&self, gap: f64, v_leader: f64, b_leader: f64) -> f64 {
        let b = self.decel_mps2;
        v_stop(
            gap + brake_gap(v_leader, b.max2(b_leader), 0.0),
            b,
            self.tau_s,
        )
    }

    #[inline]
    fn finalize_parts(&self, v: f64, v_pos: f64, r: f64) -> (f64, f64, f64) {
        let v_min = (v - self.decel_mps2)
            .max2(0.0)
            .min2(v_pos.max2((v - self.emergency_decel_mps2).max2(0.0)));
        let v_max = v_min.max2(self.max_next_speed(v).min2(v_pos));
        let a = self.accel_mps2;
        let dawdled = v_max - self.sigma * r * v_max.min2(a);
        (v_min, v_min.max2(dawdled.max2(0.0)), v_max)
    }

    #[inline]
    fn finalize(&self, v: f64, v_pos: f64, r: f64) -> f64 {
        let v_min = (v - self.decel_mps2)
            .max2(0.0)
            .min2(v_pos.max2((v - self.emergency_decel_mps2).max2(0.0)));
        let v_max = v_min.max2(self.max_next_speed(v).min2(v_pos));
        let a = self.accel_mps2;
        let dawdled = v_max - self.sigma * r * v_max.min2(a);
        let v_next = v_min.max2(dawdled.max2(0.0));
        // SUMO snaps speeds below NUMERICAL_EPS_SPEED to a standstill
        if v_next < SPEED_SNAP_MPS { 0.0 } else { v_next }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brake_gap_by_hand() {
        // v = 10, b = 4.5: n = 2, 2*10 - 4.5*3 = 6.5
        assert!((brake_gap(10.0, 4.5, 0.0) - 6.5).abs() < 1e-12);
        assert!((brake_gap(10.0, 4.5, 1.0) - 16.5).abs() < 1e-12);
        assert_eq!(brake_gap(3.0, 4.5, 0.0), 0.0);
    }

    #[test]
    fn v_stop_stops_within_the_gap() {
        let t = VehicleType::default();
        for gap in [0.5, 3.0, 10.0, 25.0, 80.0] {
            let v = v_stop(gap, t.decel_mps2, 1.0);
            // driving v for the reaction step, then braking with b, must fit into the gap
            assert!(
                v + brake_gap(v, t.decel_mps2, 0.0) <= gap + 1e-9,
                "gap {gap}: v {v}"
            );
            // and a slightly higher speed does not
            let w = v + 0.05;
            assert!(w + brake_gap(w, t.decel_mps2, 0.0) > gap - EPS, "gap {gap}");
        }
        assert_eq!(v_stop(0.0005, 4.5, 1.0), 0.0);
        // both sides of the n = 0 shortcut agree with the closed form
        for gap in [0.002, 1.0, 4.4, 4.5009, 4.501, 4.5011, 6.0] {
            let g: f64 = gap - EPS;
            let h: f64 = 1.0;
            let n = (0.5 - (h - 0.5 * (1.0 + 4.0 * ((2.0 * g / 4.5 - h) + h * h)).sqrt())).floor();
            let d = 0.5 * n * (n - 1.0) * 4.5 + n * 4.5 * h;
            let closed = n * 4.5 + (g - d) / (n + h);
            assert!((v_stop(gap, 4.5, 1.0) - closed).abs() < 1e-12, "gap {gap}");
        }
    }

    /// The engine skips a leader or a stop line that cannot bind below the bound it has.
    #[test]
    fn skipped_constraints_cannot_bind() {
        for tau in [1.0, 0.5, 1.5] {
            let t = VehicleType {
                tau_s: tau,
                ..VehicleType::default()
            };
            let b = t.decel_mps2;
            let bounds = Bounds::new(b, tau);
            for i in 0..=600 {
                let x = f64::from(i) * 0.05;
                let g = bounds.stop_gap(x);
                assert!(v_stop(g, b, tau) >= x, "x={x} tau={tau}");
                assert!(v_stop(bounds.stop_gap_1s(x), b, 1.0) >= x, "x={x}");
                // and the bounds are not wildly loose (the slack b/8 is worth b/8τ of speed)
                assert!(
                    v_stop(g, b, tau) < x + 1.0 / tau.min(1.0),
                    "x={x} tau={tau}"
                );
                assert!(v_stop(bounds.stop_gap_1s(x), b, 1.0) < x + 1.0, "x={x}");
                assert!(
                    brake_gap(x, b, 0.0) >= bounds.brake_gap_lower(x) - 1e-12,
                    "x={x}"
                );
                let upper = bounds.brake_gap_upper(x);
                assert!(
                    upper >= brake_gap(x, b, tau) && upper < brake_gap(x, b, tau) + b,
                    "x={x}"
                );
                for vl in [0.0, 3.0, 9.0, 15.0] {
                    let gap = g - bounds.brake_gap_lower(vl);
                    if gap < 0.0 {
                        continue; // the engine never skips a negative gap
                    }
                    for v in [0.0, x, x + 3.0] {
                        assert!(
                            t.safe_follow(gap, v, vl, t.apparent_decel_mps2)
                                >= x.min2(v_stop(g, b, tau)),
                            "x={x} vl={vl} tau={tau}"
                        );
                    }
                }
            }
        }
    }

    /// The engine's look-ahead stops at `far = max_v + brakeGap(max_v, b, tau) + 1`: nothing
    /// farther away may bind below the acceleration bound.
    #[test]
    fn nothing_beyond_the_lookahead_binds() {
        let t = VehicleType::default();
        for i in 0..=400 {
            let v = f64::from(i) * 0.1;
            let max_v = t.max_next_speed(v);
            let far = max_v + brake_gap(max_v, t.decel_mps2, t.tau_s) + 1.0;
            for extra in [0.0, 0.5, 3.0, 50.0] {
                let d = far + extra;
                assert!(t.follow_speed(d, v, 0.0) >= max_v, "follow v={v} d={d}");
                assert!(t.stop_speed(d - 1.0, v) >= max_v, "stop v={v} d={d}");
                for target in [0.0, 6.51, 10.41, 13.89] {
                    assert!(
                        t.free_speed(d, target) >= max_v.min2(t.free_speed(1e9, target)),
                        "free v={v} d={d}"
                    );
                    assert!(
                        t.free_speed(d, target) >= max_v,
                        "free v={v} d={d} target={target}"
                    );
                }
            }
        }
    }

    #[test]
    fn free_speed_reaches_target() {
        let t = VehicleType::default();
        assert_eq!(t.free_speed(3.0, 6.51), 6.51);
        let v = t.free_speed(40.0, 6.51);
        assert!(v > 6.51 && v < 20.0);
    }

    #[test]
    fn finalize_without_dawdling_is_min_of_bounds() {
        let t = VehicleType {
            sigma: 0.0,
            ..VehicleType::default()
        };
        assert_eq!(t.finalize(10.0, 30.0, 0.7), 12.6);
        assert_eq!(t.finalize(10.0, 8.0, 0.7), 8.0);
        // cannot brake harder than b unless the bound requires it, and never below v - B
        assert_eq!(t.finalize(10.0, 0.0, 0.7), 1.0);
    }
}
