//! Snapshots: the engine's whole state at one moment, to return to. A lookahead controller
//! tries each candidate green on a copy and keeps the original untouched; a clone continues
//! bit for bit as the original would, because every random stream and pending arrival is part
//! of the state.

use crate::engine::Engine;

/// A copy of an engine's whole state at one moment ([`Engine::snapshot`]).
#[derive(Clone)]
pub struct Snapshot(Engine);

impl Snapshot {
    /// The simulation time at which the snapshot was taken, s.
    pub fn time_s(&self) -> u32 {
        self.0.time_s
    }
}

impl Engine {
    /// The engine's state now: vehicles, backlogs, pending arrivals, random streams, detectors
    /// and the emission totals.
    pub fn snapshot(&self) -> Snapshot {
        Snapshot(self.clone())
    }

    /// Returns to `snapshot`'s state (reusing this engine's allocations where it can).
    pub fn restore(&mut self, snapshot: &Snapshot) {
        self.clone_from(&snapshot.0);
    }

    /// Redraws the future from `seed`: the Poisson arrivals still to come (from the same demand
    /// rates; the exponential gaps are memoryless, so redrawing the pending ones from now is
    /// exact), the speed factors of vehicles not yet drawn and the dawdling. The vehicles in the
    /// network and in the backlogs stay as they are. A sampled lookahead uses it to try a
    /// candidate against futures the controller cannot know.
    pub fn resample_future(&mut self, seed: u64) {
        use rand::SeedableRng;
        use rand_pcg::Pcg64Mcg;
        let now_s = f64::from(self.time_s);
        if let Some(arrivals) = &mut self.arrivals {
            arrivals.resample_after(now_s, seed);
        }
        self.rng_speed = Pcg64Mcg::seed_from_u64(greentime_scenario::mix_seed(seed, 2));
        self.rng_dawdle = Pcg64Mcg::seed_from_u64(greentime_scenario::mix_seed(seed, 3));
    }
}
