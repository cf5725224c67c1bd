//! Vehicle types: the car-following parameters both simulators share, SUMO 1.28's defaults per
//! vehicle class, and the HBEFA4 emission classes those defaults map to (read off SUMO's
//! `SUMOVTypeParameter::VClassDefaultValues` and checked against the binary; see
//! `docs/scenario.md`).

use std::fmt;

/// A vehicle type's parameters; the default is SUMO's default passenger car.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleType {
    /// Length, m.
    pub length_m: f64,
    /// Gap kept to the leader when standing, m.
    pub min_gap_m: f64,
    /// Maximum acceleration, m/s².
    pub accel_mps2: f64,
    /// Comfortable deceleration, m/s².
    pub decel_mps2: f64,
    /// Deceleration in an emergency, m/s².
    pub emergency_decel_mps2: f64,
    /// The deceleration followers assume of this vehicle, m/s².
    pub apparent_decel_mps2: f64,
    /// Driver imperfection (dawdling) in [0, 1].
    pub sigma: f64,
    /// Reaction time (the desired time headway), s.
    pub tau_s: f64,
    /// Top speed, m/s.
    pub max_speed_mps: f64,
    /// Standard deviation of the speed factor (mean [`VehicleType::speed_factor_mean`],
    /// redrawn into [`VehicleType::speed_factor_min`, `speed_factor_max`]).
    pub speed_dev: f64,
    /// Mean of the speed factor (SUMO's `speedFactor` mean, 1 by default).
    pub speed_factor_mean: f64,
    /// Lowest speed factor drawn.
    pub speed_factor_min: f64,
    /// Highest speed factor drawn.
    pub speed_factor_max: f64,
}

impl Default for VehicleType {
    fn default() -> Self {
        VehicleType {
            length_m: 5.0,
            min_gap_m: 2.5,
            accel_mps2: 2.6,
            decel_mps2: 4.5,
            emergency_decel_mps2: 9.0,
            apparent_decel_mps2: 4.5,
            sigma: 0.5,
            tau_s: 1.0,
            max_speed_mps: 55.56,
            speed_dev: 0.1,
            speed_factor_mean: 1.0,
            speed_factor_min: 0.2,
            speed_factor_max: 2.0,
        }
    }
}

/// The HBEFA4 emission classes SUMO 1.28 gives its vehicle classes by default; the native
/// engine has their coefficients.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum EmissionClass {
    /// `HBEFA4/PC_petrol_Euro-4`: passenger cars, taxis (SUMO's default).
    PassengerPetrolEuro4,
    /// `HBEFA4/LCV_diesel_N1-III_Euro-6ab`: delivery vans, emergency vehicles.
    LightCommercialDiesel,
    /// `HBEFA4/RT_le7.5t_Euro-VI_A-C`: rigid trucks up to 7.5 t.
    RigidTruck,
    /// `HBEFA4/TT_AT_gt34-40t_Euro-VI_A-C`: trucks with trailers.
    TruckTrailer,
    /// `HBEFA4/UBus_Std_gt15-18t_Euro-VI_A-C`: urban buses.
    UrbanBus,
    /// `HBEFA4/Coach_3-Axes_gt18t_Euro-VI_A-C`: coaches.
    Coach,
    /// `HBEFA4/zero` (and `Zero/default`): no emissions (bicycles, electric vehicles).
    Zero,
}

impl EmissionClass {
    /// The classes and their SUMO names.
    pub const ALL: [(EmissionClass, &'static str); 7] = [
        (
            EmissionClass::PassengerPetrolEuro4,
            "HBEFA4/PC_petrol_Euro-4",
        ),
        (
            EmissionClass::LightCommercialDiesel,
            "HBEFA4/LCV_diesel_N1-III_Euro-6ab",
        ),
        (EmissionClass::RigidTruck, "HBEFA4/RT_le7.5t_Euro-VI_A-C"),
        (
            EmissionClass::TruckTrailer,
            "HBEFA4/TT_AT_gt34-40t_Euro-VI_A-C",
        ),
        (
            EmissionClass::UrbanBus,
            "HBEFA4/UBus_Std_gt15-18t_Euro-VI_A-C",
        ),
        (
            EmissionClass::Coach,
            "HBEFA4/Coach_3-Axes_gt18t_Euro-VI_A-C",
        ),
        (EmissionClass::Zero, "HBEFA4/zero"),
    ];

    /// The class of a SUMO `emissionClass` name (`default` and `unknown` are SUMO's aliases of
    /// the passenger class).
    pub fn from_sumo(name: &str) -> Option<EmissionClass> {
        match name {
            "default" | "unknown" | "HBEFA4/default" => {
                return Some(EmissionClass::PassengerPetrolEuro4);
            }
            "Zero" | "Zero/default" | "zero" => return Some(EmissionClass::Zero),
            _ => {}
        }
        Self::ALL
            .iter()
            .find(|(_, n)| n.eq_ignore_ascii_case(name))
            .map(|(c, _)| *c)
    }

    /// SUMO's name of the class.
    pub fn sumo_name(self) -> &'static str {
        Self::ALL
            .iter()
            .find(|(c, _)| *c == self)
            .map(|(_, n)| *n)
            .expect("every class is listed")
    }
}

impl fmt::Display for EmissionClass {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.sumo_name())
    }
}

/// SUMO's vehicle classes with their own defaults.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum VClass {
    /// `passenger` (also `private`, `hov`, `custom1`, `custom2`, `vip`, and no vClass).
    Passenger,
    /// `taxi`.
    Taxi,
    /// `bus`.
    Bus,
    /// `coach`.
    Coach,
    /// `delivery`.
    Delivery,
    /// `truck`.
    Truck,
    /// `trailer`.
    Trailer,
    /// `motorcycle`.
    Motorcycle,
    /// `moped`.
    Moped,
    /// `bicycle`.
    Bicycle,
    /// `emergency`.
    Emergency,
    /// `evehicle`.
    EVehicle,
    /// `ignoring`.
    Ignoring,
}

/// A vehicle class's defaults: SUMO 1.28's values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClassDefaults {
    /// The car-following parameters and speed-factor distribution.
    pub params: VehicleType,
    /// Width, m (for the emission model's frontal area).
    pub width_m: f64,
    /// Height, m.
    pub height_m: f64,
    /// Mass, kg (for the emission model's coasting threshold).
    pub mass_kg: f64,
    /// The default emission class, as SUMO names it.
    pub emission: &'static str,
}

impl VClass {
    /// The class of a SUMO `vClass` name; `None` for classes greentime has no defaults for
    /// (rail, pedestrians, ships, ...).
    pub fn from_sumo(name: &str) -> Option<VClass> {
        Some(match name {
            "passenger" | "private" | "hov" | "custom1" | "custom2" | "vip" => VClass::Passenger,
            "taxi" => VClass::Taxi,
            "bus" => VClass::Bus,
            "coach" => VClass::Coach,
            "delivery" => VClass::Delivery,
            "truck" => VClass::Truck,
            "trailer" => VClass::Trailer,
            "motorcycle" => VClass::Motorcycle,
            "moped" => VClass::Moped,
            "bicycle" => VClass::Bicycle,
            "emergency" => VClass::Emergency,
            "evehicle" => VClass::EVehicle,
            "ignoring" => VClass::Ignoring,
            _ => return None,
        })
    }

    /// SUMO 1.28's defaults for the class.
    pub fn defaults(self) -> ClassDefaults {
        const PC: &str = "HBEFA4/PC_petrol_Euro-4";
        const LCV: &str = "HBEFA4/LCV_diesel_N1-III_Euro-6ab";
        const ZERO: &str = "HBEFA4/zero";
        // (length, minGap, maxSpeed km/h, width, height, accel, decel, emergencyDecel,
        //  speedDev, mass, emission class)
        let (len, gap, kmh, w, h, a, b, e, dev, mass, em) = match self {
            VClass::Passenger => (5.0, 2.5, 200.0, 1.8, 1.5, 2.6, 4.5, 9.0, 0.1, 1500.0, PC),
            VClass::Taxi => (5.0, 2.5, 200.0, 1.8, 1.5, 2.6, 4.5, 9.0, 0.05, 1500.0, PC),
            VClass::Bus => (
                12.0,
                2.5,
                100.0,
                2.5,
                3.4,
                1.2,
                4.0,
                7.0,
                0.0,
                12000.0,
                "HBEFA4/UBus_Std_gt15-18t_Euro-VI_A-C",
            ),
            VClass::Coach => (
                14.0,
                2.5,
                100.0,
                2.6,
                4.0,
                2.0,
                4.0,
                7.0,
                0.05,
                25000.0,
                "HBEFA4/Coach_3-Axes_gt18t_Euro-VI_A-C",
            ),
            VClass::Delivery => (
                6.5, 2.5, 200.0, 2.16, 2.86, 2.6, 4.5, 9.0, 0.05, 5000.0, LCV,
            ),
            VClass::Truck => (
                7.1,
                2.5,
                130.0,
                2.4,
                2.4,
                1.3,
                4.0,
                7.0,
                0.05,
                4500.0,
                "HBEFA4/RT_le7.5t_Euro-VI_A-C",
            ),
            VClass::Trailer => (
                16.5,
                2.5,
                130.0,
                2.55,
                4.0,
                1.1,
                4.0,
                7.0,
                0.05,
                13000.0,
                "HBEFA4/TT_AT_gt34-40t_Euro-VI_A-C",
            ),
            VClass::Motorcycle => (
                2.2,
                2.5,
                200.0,
                0.9,
                1.5,
                6.0,
                10.0,
                10.0,
                0.1,
                200.0,
                "HBEFA4/MC_4S_gt250cc_preEuro",
            ),
            VClass::Moped => (
                2.1,
                2.5,
                60.0,
                0.78,
                1.7,
                1.1,
                7.0,
                10.0,
                0.1,
                80.0,
                "HBEFA4/Moped_le50cc_Euro-2",
            ),
            VClass::Bicycle => (1.6, 0.5, 50.0, 0.65, 1.7, 1.2, 3.0, 7.0, 0.1, 10.0, ZERO),
            VClass::Emergency => (6.5, 2.5, 200.0, 2.16, 2.86, 2.6, 4.5, 9.0, 0.0, 5000.0, LCV),
            VClass::EVehicle => (5.0, 2.5, 200.0, 1.8, 1.5, 2.6, 4.5, 9.0, 0.1, 1500.0, ZERO),
            VClass::Ignoring => (5.0, 2.5, 200.0, 1.8, 1.5, 2.6, 4.5, 9.0, 0.0, 1500.0, PC),
        };
        let max_speed_mps = kmh / 3.6;
        ClassDefaults {
            params: VehicleType {
                length_m: len,
                min_gap_m: gap,
                accel_mps2: a,
                decel_mps2: b,
                emergency_decel_mps2: e,
                apparent_decel_mps2: b,
                sigma: 0.5,
                tau_s: 1.0,
                max_speed_mps,
                speed_dev: dev,
                speed_factor_mean: 1.0,
                speed_factor_min: 0.2,
                speed_factor_max: 2.0,
            },
            width_m: w,
            height_m: h,
            mass_kg: mass,
            emission: em,
        }
    }
}
