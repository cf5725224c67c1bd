//! HBEFA4 emissions (`HelpersHBEFA4`), mg/s: the default class `PC_petrol_Euro-4` with its
//! constants folded (the study's hot path), and every class SUMO's vehicle-class defaults map
//! to, with the vehicle type's mass and frontal area in the coasting cut-off.

use greentime_scenario::EmissionClass;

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
    // they would skip (docs/engine.md, "Speed")
    let keep = f64::from(u8::from(!cut_off));
    (co2 * keep, fuel * keep)
}

/// (CO2, fuel) coefficients f0..f6 of a class, as SUMO 1.28 computes them (checked against
/// its emission output to 1e-8 mg/s over hundreds of (v, a) points per class).
fn coefficients(class: EmissionClass) -> (Coeffs, Coeffs) {
    match class {
        EmissionClass::PassengerPetrolEuro4 => (CO2, FUEL),
        EmissionClass::LightCommercialDiesel => (
            [1949.0, 34.07, 659.6, 0.0, 0.2332, 230.6, 8.244],
            [626.5, 10.95, 212.0, 0.0, 0.07494, 74.10, 2.649],
        ),
        EmissionClass::RigidTruck => (
            [1936.0, 0.0, 0.0, 16.21, 0.006403, 551.1, 12.03],
            [622.1, 0.0, 0.0, 5.211, 0.002058, 177.1, 3.866],
        ),
        EmissionClass::TruckTrailer => (
            [7734.0, 719.4, 18330.0, 0.0, 0.0, 1751.0, 0.0],
            [2486.0, 231.2, 5891.0, 0.0, 0.0, 562.8, 0.0],
        ),
        EmissionClass::UrbanBus => (
            [2775.0, 651.0, 2643.0, 0.0, 0.0, 1627.0, 0.0],
            [891.8, 209.2, 849.3, 0.0, 0.0, 522.9, 0.0],
        ),
        EmissionClass::Coach => (
            [2381.0, 839.1, 4333.0, 0.0, 0.0, 2056.0, 0.0],
            [765.1, 269.7, 1393.0, 0.0, 0.0, 660.8, 0.0],
        ),
        EmissionClass::Zero => ([0.0; 7], [0.0; 7]),
    }
}

/// The emission model of one vehicle type: its class's coefficients and the coasting
/// threshold's parameters from its mass and frontal area.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Emitter {
    co2: Coeffs,
    fuel: Coeffs,
    /// `incl` of the coasting threshold: A/m · (−9.05337017) − 1.7774e-4.
    incl: f64,
    /// The threshold's constant part: 1.066e-5·m − 0.38347107 − 20·incl.
    at_0: f64,
}

impl Emitter {
    /// The model of `class` for a vehicle of `mass_kg` and frontal area `front_area_m2`.
    pub fn new(class: EmissionClass, mass_kg: f64, front_area_m2: f64) -> Emitter {
        let (co2, fuel) = coefficients(class);
        let incl = (front_area_m2 / mass_kg) * (-9.053_370_17) - 1.7774e-4;
        Emitter {
            co2,
            fuel,
            incl,
            at_0: 1.066e-5 * mass_kg - 0.383_471_07 - 20.0 * incl,
        }
    }

    /// SUMO's default passenger car.
    pub fn passenger() -> Emitter {
        Emitter::new(EmissionClass::PassengerPetrolEuro4, MASS_KG, AREA_M2)
    }

    /// CO2 and fuel rates (mg/s) at speed `v` and acceleration `a`.
    #[inline]
    pub fn rates_mg_per_s(&self, v: f64, a: f64) -> (f64, f64) {
        let coast_at = |v: f64| (self.incl * v + self.at_0).min2(0.0);
        let coast = if v < COAST_LOW_MPS {
            coast_at(COAST_LOW_MPS) * v / COAST_LOW_MPS
        } else {
            coast_at(v)
        };
        if v > 0.5 && a < coast {
            return (0.0, 0.0);
        }
        let (v2, av) = (v * v, a * v);
        let rate = |c: &Coeffs| {
            (c[0] + c[1] * v + c[2] * a + c[3] * v2 + c[4] * v2 * v + c[5] * av + c[6] * av * v)
                .max2(0.0)
        };
        (rate(&self.co2), rate(&self.fuel))
    }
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

    /// The general model gives the folded passenger model's numbers, and each class its own.
    #[test]
    fn every_class_by_its_coefficients() {
        let pc = Emitter::passenger();
        for (v, a) in [
            (0.0, 0.0),
            (13.89, 0.0),
            (5.0, 1.2),
            (10.0, -3.0),
            (2.0, -0.5),
            (0.3, -2.0),
        ] {
            let (c1, f1) = pc.rates_mg_per_s(v, a);
            let (c2, f2) = co2_fuel_mg_per_s(v, a);
            assert!(
                (c1 - c2).abs() < 1e-9 && (f1 - f2).abs() < 1e-9,
                "v {v} a {a}"
            );
        }
        // a truck at 13.89 m/s cruising: f0 + f3·v² + f4·v³ (RT_le7.5t has no linear term)
        let truck = Emitter::new(
            EmissionClass::RigidTruck,
            4500.0,
            2.4 * 2.4 * std::f64::consts::PI / 4.0,
        );
        let v: f64 = 13.89;
        let (co2, _) = truck.rates_mg_per_s(v, 0.0);
        assert!((co2 - (1936.0 + 16.21 * v * v + 0.006403 * v.powi(3))).abs() < 1e-9);
        // a bus idles at f0
        let bus = Emitter::new(
            EmissionClass::UrbanBus,
            12000.0,
            2.5 * 3.4 * std::f64::consts::PI / 4.0,
        );
        assert_eq!(bus.rates_mg_per_s(0.0, 0.0), (2775.0, 891.8));
        assert_eq!(
            Emitter::new(EmissionClass::Zero, 10.0, 1.0).rates_mg_per_s(5.0, 1.0),
            (0.0, 0.0)
        );
    }
}
