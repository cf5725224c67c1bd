//! HBEFA4 `PC_petrol_Euro-4` emissions, SUMO's default class (`HelpersHBEFA4`); mg/s.

use crate::krauss::MinMax2;

/// Coefficients f0..f6 of one pollutant.
type Coeffs = [f64; 7];

const CO2: Coeffs = [1521.0, 15.59, 695.1, 0.0, 0.1199, 132.5, 3.434];
const FUEL: Coeffs = [493.1, 5.054, 225.3, 0.0, 0.03887, 42.96, 1.113];

const MASS_KG: f64 = 1500.0;
const AREA_M2: f64 = 1.8 * 1.5 * std::f64::consts::PI / 4.0;
const COAST_LOW_MPS: f64 = 10.0 / 3.6;

/// Acceleration below which the engine is cut off while coasting (fuel cut), m/s².
#[inline]
fn coast_accel(v: f64) -> f64 {
    let i = (AREA_M2 / MASS_KG) * (-9.053_370_17) - 1.7774e-4;
    let at = |v: f64| (i * v + 1.066e-5 * MASS_KG - 0.383_471_07 - 20.0 * i).min2(0.0);
    if v < COAST_LOW_MPS {
        at(COAST_LOW_MPS) * v / COAST_LOW_MPS
    } else {
        at(v)
    }
}

#[inline]
fn rate(c: &Coeffs, v: f64, a: f64) -> f64 {
    (c[0] + c[1] * v + c[2] * a + c[3] * v * v + c[4] * v * v * v + c[5] * a * v + c[6] * a * v * v)
        .max2(0.0)
}

/// CO2 and fuel rates (mg/s) at speed `v` (m/s) and acceleration `a` (m/s²).
#[inline]
pub fn co2_fuel_mg_per_s(v: f64, a: f64) -> (f64, f64) {
    if v == 0.0 && a == 0.0 {
        return (CO2[0], FUEL[0]); // standing still: the most common case
    }
    if v > 0.5 && a < coast_accel(v) {
        return (0.0, 0.0);
    }
    (rate(&CO2, v, a), rate(&FUEL, v, a))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn idling_and_cruising() {
        let (co2, fuel) = co2_fuel_mg_per_s(0.0, 0.0);
        assert_eq!((co2, fuel), (1521.0, 493.1));
        let v: f64 = 13.89;
        let (co2, _) = co2_fuel_mg_per_s(v, 0.0);
        assert!((co2 - (1521.0 + 15.59 * v + 0.1199 * v.powi(3))).abs() < 1e-9);
        // braking hard at speed: fuel cut-off
        assert_eq!(co2_fuel_mg_per_s(10.0, -3.0), (0.0, 0.0));
    }
}
