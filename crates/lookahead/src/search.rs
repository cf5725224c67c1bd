//! The candidate search: each candidate green is run on forks of the shadow, the later greens
//! by the base controller, until the window ends; its cost is the network's halting
//! vehicle-seconds over the window (the delay metric's numerator), averaged over the futures.

use greentime_control::{Controller, DecisionLoop};
use greentime_engine::Engine;
use greentime_scenario::mix_seed;
use greentime_simulator::{SimError, Simulator};
use rayon::prelude::*;

use crate::controller::BaseFactory;

/// The futures a candidate is tried against.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Arrivals {
    /// The run's true future: its arrivals and dawdling, as the real run will have them (on the
    /// native backend the shadow is the run's exact twin). What this reaches is the floor.
    Clairvoyant,
    /// `futures` futures redrawn from the demand's rates at each decision (the vehicles in the
    /// network now are known; what arrives later, and how drivers dawdle, is not).
    Sampled {
        /// Futures per candidate (their costs are averaged).
        futures: u32,
        /// Seeds the draws (mixed with the decision's time and the future's index).
        seed: u64,
    },
}

impl Arrivals {
    /// Futures each option is tried against.
    pub fn futures(self) -> u32 {
        match self {
            Arrivals::Clairvoyant => 1,
            Arrivals::Sampled { futures, .. } => futures.max(1),
        }
    }

    /// Sets `fork` to face future `k` of the decision at its current time: unchanged when
    /// clairvoyant, else redrawn from a seed of the decision's time and `k` (so that every
    /// option of a decision faces the same futures: common random numbers).
    pub(crate) fn face(self, fork: &mut DecisionLoop<Engine>, k: u32) {
        if let Arrivals::Sampled { seed, .. } = self {
            let t = u64::from(fork.simulator().time_s());
            fork.simulator_mut()
                .resample_future(mix_seed(mix_seed(seed, t), u64::from(k)));
        }
    }
}

/// How a [`crate::Lookahead`] searches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LookaheadConfig {
    /// The futures the candidates are tried against.
    pub arrivals: Arrivals,
    /// Seconds looked ahead from each green start; `None`: two cycles of the signal program.
    pub horizon_s: Option<u32>,
    /// Step of the coarse grid of candidate greens, s (from the minimum green, plus the
    /// maximum); then every second within a step of the best. 1 tries every green.
    pub coarse_step_s: u32,
    /// Seconds of halting charged for each vehicle halting on the controlled lanes when a
    /// rollout's window ends: a price for the queues a candidate leaves behind, which a window
    /// does not see clear (0: none, the window's halting only).
    pub terminal_s: f64,
}

impl Default for LookaheadConfig {
    fn default() -> LookaheadConfig {
        LookaheadConfig {
            arrivals: Arrivals::Clairvoyant,
            horizon_s: None,
            coarse_step_s: 5,
            terminal_s: 0.0,
        }
    }
}

/// One decision's search over the shadow as it stands at the green start.
pub(crate) struct Search<'a> {
    pub(crate) shadow: &'a DecisionLoop<Engine>,
    pub(crate) base: &'a BaseFactory,
    pub(crate) window_end_s: u32,
    pub(crate) arrivals: Arrivals,
    pub(crate) terminal_s: f64,
}

/// What a search found.
pub(crate) struct Found {
    /// The green to run, s.
    pub(crate) green_s: u32,
    /// Rollouts run (candidates × futures).
    pub(crate) rollouts: u64,
    /// Seconds simulated by them.
    pub(crate) sim_s: u64,
}

impl Search<'_> {
    /// The best green for the phase due now, within its bounds, searched coarse then fine; with
    /// clairvoyant futures the base controller's own choice competes too, so that the
    /// lookahead is never worse than its base over a window that reaches the run's end.
    pub(crate) fn best(&self, coarse_step_s: u32) -> Result<Found, SimError> {
        let phase = self.shadow.decision().phase_plan().clone();
        let (min_s, max_s) = (phase.min_green_s, phase.max_green_s.max(phase.min_green_s));
        let step = coarse_step_s.max(1);
        let mut greens: Vec<u32> = (min_s..=max_s).step_by(step as usize).collect();
        if greens.last() != Some(&max_s) {
            greens.push(max_s);
        }
        let mut tried = self.costs(&greens)?;
        let best = best_of(&tried).0;
        let fine: Vec<u32> = (best.saturating_sub(step - 1).max(min_s)
            ..=(best + step - 1).min(max_s))
            .filter(|g| !greens.contains(g))
            .collect();
        tried.extend(self.costs(&fine)?);
        let futures = self.futures();
        let mut rollouts = tried.len() as u64 * u64::from(futures);
        if self.arrivals == Arrivals::Clairvoyant {
            let (green_s, cost) = rollout(self.fork(0), self.base, None, self.terminal_s)?;
            tried.push((green_s, cost));
            rollouts += 1;
        }
        let window_s = u64::from(self.window_end_s - self.shadow.simulator().time_s());
        Ok(Found {
            green_s: best_of(&tried).0,
            rollouts,
            sim_s: rollouts * window_s,
        })
    }

    fn futures(&self) -> u32 {
        self.arrivals.futures()
    }

    /// (green, mean cost over the futures) of each candidate, in parallel. The forks are made
    /// here, one per candidate and future, and handed to the workers (the engine's per-step
    /// scratch is not shareable between threads, but a fork can move to one).
    fn costs(&self, greens: &[u32]) -> Result<Vec<(u32, f64)>, SimError> {
        let futures = self.futures();
        let forks: Vec<(u32, u32, DecisionLoop<Engine>)> = greens
            .iter()
            .flat_map(|&g| (0..futures).map(move |k| (g, k)))
            .map(|(g, k)| (g, k, self.fork(k)))
            .collect();
        let (base, terminal_s) = (self.base, self.terminal_s);
        let costs: Vec<(u32, f64)> = forks
            .into_par_iter()
            .map(|(g, _, fork)| Ok((g, rollout(fork, base, Some(g), terminal_s)?.1)))
            .collect::<Result<_, SimError>>()?;
        Ok(greens
            .iter()
            .map(|&g| {
                let sum: f64 = costs.iter().filter(|c| c.0 == g).map(|c| c.1).sum();
                (g, sum / f64::from(futures))
            })
            .collect())
    }

    /// A fork of the shadow until the window's end, facing future `k`.
    fn fork(&self, k: u32) -> DecisionLoop<Engine> {
        let mut fork = self.shadow.fork(self.window_end_s);
        self.arrivals.face(&mut fork, k);
        fork
    }
}

/// Runs `first` (the base controller's choice when `None`) on `fork` and then the base
/// controller until the fork's horizon; returns the green run first and the network's halting
/// vehicle-seconds over the window, plus `terminal_s` for each vehicle halting at its end.
fn rollout(
    mut fork: DecisionLoop<Engine>,
    base: &BaseFactory,
    first: Option<u32>,
    terminal_s: f64,
) -> Result<(u32, f64), SimError> {
    let mut base: Box<dyn Controller + Send> = base();
    let who = "the lookahead's base controller";
    let first = match first {
        Some(g) => fork.run_green(f64::from(g), "the lookahead")?,
        None => {
            let g = base.green_s(&fork.decision());
            fork.run_green_with(g, who, |d| base.extend(d))?
        }
    };
    let mut cost = first.network_halting_veh_s;
    while !fork.done() {
        let g = base.green_s(&fork.decision());
        cost += fork
            .run_green_with(g, who, |d| base.extend(d))?
            .network_halting_veh_s;
    }
    Ok((first.green_s, cost + terminal_cost(&fork, terminal_s)))
}

/// `terminal_s` for each vehicle halting on the controlled lanes of `fork` now (0 when
/// `terminal_s` is 0: the cost is then the window's halting alone, bit for bit).
pub(crate) fn terminal_cost(fork: &DecisionLoop<Engine>, terminal_s: f64) -> f64 {
    if terminal_s == 0.0 {
        return 0.0;
    }
    let halting: u32 = fork.simulator().readings().iter().map(|r| r.halting).sum();
    terminal_s * f64::from(halting)
}

/// The cheapest (green, cost); ties go to the shorter green.
fn best_of(tried: &[(u32, f64)]) -> (u32, f64) {
    tried
        .iter()
        .copied()
        .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
        .expect("at least one candidate")
}
