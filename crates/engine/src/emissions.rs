//! HBEFA4 `PC_petrol_Euro-4` emissions, SUMO's default class (`HelpersHBEFA4`); mg/s.

use crate::krauss::MinMax2;

/// Coefficients f0..f6 of one pollutant.
type Coeffs = [f64; 7];

const CO2: Coeffs = [1521.0, 15.59, 695.1, 0.0, 0.1199, 132.5, 3.434];
const FUEL: Coeffs = [493.1, 5.054, 225.3, 0.0, 0.03887, 42.96, 1.113];

const MASS_KG: f64 = 1500.0;
const AREA_M2: f64 = 1.8 * 1.5 * std::f64::consts::PI / 4.0;
const COAST_LOW_MPS: f64 = 10.0 / 3.6;

/// Acceleration below which the engine is cut off while coasting (fuel cut), m/s²:
/// min(0, i·v + 1.066e-5·m − 0.38347107 − 20·i), scaled linearly to 0 below 10 km/h.
#[inline]
fn coast_accel(v: f64) -> f64 {
    const I: f64 = (AREA_M2 / MASS_KG) * (-9.053_370_17) - 1.7774e-4;
    // the constant part, and the slope below 10 km/h, folded once (the threshold moves by an
    // ulp at most, which no acceleration in a run falls between)
    const AT_0: f64 = 1.066e-5 * MASS_KG - 0.383_471_07 - 20.0 * I;
    const LOW_SLOPE: f64 = (I * COAST_LOW_MPS + AT_0) / COAST_LOW_MPS;
    // both branches computed, then selected: this runs for every moving vehicle every second
    let low = (LOW_SLOPE * v).min2(0.0);
    let high = (I * v + AT_0).min2(0.0);
    if v < COAST_LOW_MPS { low } else { high }
}

/// CO2 and fuel rates (mg/s) of a vehicle standing still: `co2_fuel_mg_per_s(0, 0)`.
pub const STANDING_MG_PER_S: (f64, f64) = (CO2[0], FUEL[0]);

/// CO2 and fuel rates (mg/s) at speed `v` (m/s) and acceleration `a` (m/s²).
#[inline]
pub fn co2_fuel_mg_per_s(v: f64, a: f64) -> (f64, f64) {
    let (v2, av) = (v * v, a * v);
    let (v3, av2) = (v2 * v, av * v);
    // f3 (the v² term) is zero for this class: adding 0·v² changes no sum, so it is left out
    const { assert!(CO2[3] == 0.0 && FUEL[3] == 0.0) };
    let rate =
        |c: &Coeffs| (c[0] + c[1] * v + c[2] * a + c[4] * v3 + c[5] * av + c[6] * av2).max2(0.0);
    let (co2, fuel) = (rate(&CO2), rate(&FUEL));
    let cut_off = v > 0.5 && a < coast_accel(v);
    // no branches: whether a vehicle stands, coasts or pulls away changes from one
    // vehicle-step to the next, and mispredicted branches cost more here than the arithmetic
    // they would skip (measured: 13% of the day's wall time, for 2% more instructions)
    let keep = f64::from(u8::from(!cut_off));
    (co2 * keep, fuel * keep)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The folded constants give the spec's formula.
    #[test]
    fn coasting_threshold_follows_the_formula() {
        let i = (AREA_M2 / MASS_KG) * (-9.053_370_17) - 1.7774e-4;
        let at = |v: f64| (i * v + 1.066e-5 * MASS_KG - 0.383_471_07 - 20.0 * i).min(0.0);
        for v in [0.0, 0.6, 1.0, 2.7, 2.8, 5.0, 13.89, 30.0] {
            let expected = if v < COAST_LOW_MPS {
                at(COAST_LOW_MPS) * v / COAST_LOW_MPS
            } else {
                at(v)
            };
            assert!((coast_accel(v) - expected).abs() < 1e-12, "v = {v}");
        }
        assert!(coast_accel(13.89) < -0.1 && coast_accel(1.0) < 0.0);
    }

    #[test]
    fn idling_and_cruising() {
        let (co2, fuel) = co2_fuel_mg_per_s(0.0, 0.0);
        assert_eq!((co2, fuel), (1521.0, 493.1));
        assert_eq!((co2, fuel), STANDING_MG_PER_S);
        let v: f64 = 13.89;
        let (co2, _) = co2_fuel_mg_per_s(v, 0.0);
        assert!((co2 - (1521.0 + 15.59 * v + 0.1199 * v.powi(3))).abs() < 1e-9);
        // braking hard at speed: fuel cut-off
        assert_eq!(co2_fuel_mg_per_s(10.0, -3.0), (0.0, 0.0));
    }
}
