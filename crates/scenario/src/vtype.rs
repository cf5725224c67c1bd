//! Vehicle type parameters, shared by the native engine and the SUMO route files.

/// A vehicle type's parameters; the default is SUMO's default passenger car.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleType {
    pub length_m: f64,
    pub min_gap_m: f64,
    pub accel_mps2: f64,
    pub decel_mps2: f64,
    pub emergency_decel_mps2: f64,
    pub apparent_decel_mps2: f64,
    /// Driver imperfection (dawdling) in [0, 1].
    pub sigma: f64,
    pub tau_s: f64,
    pub max_speed_mps: f64,
    /// Standard deviation of the speed factor (mean 1, truncated to [0.2, 2]).
    pub speed_dev: f64,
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
        }
    }
}
