//! [`Lookahead`]: a controller like any other. It keeps a shadow of the intersection — a native
//! engine built from the same scenario, demand and seed — in step with the decisions it makes,
//! and searches each green on forks of it.

use std::sync::Arc;

use greentime_control::{Controller, Decision, DecisionLoop};
use greentime_engine::Engine;
use greentime_scenario::SignalPlan;
use greentime_simulator::{Sensors, SimError, Simulator};

use crate::search::{Arrivals, LookaheadConfig, Search};

/// Makes a fresh base controller, which runs the greens after the candidate in each rollout.
pub type BaseFactory = Arc<dyn Fn() -> Box<dyn Controller + Send> + Send + Sync>;

/// What the lookahead did over a run.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LookaheadStats {
    /// Greens decided.
    pub decisions: u64,
    /// Rollouts run (candidates × futures, over all decisions).
    pub rollouts: u64,
    /// Seconds simulated by the rollouts.
    pub rollout_sim_s: u64,
    /// Decisions at which the shadow was not at the decision's time and phase (the real run is
    /// not driven by this controller alone); the base controller decided those.
    pub out_of_step: u64,
}

/// The twin's decision process, joined to the program, and the window looked ahead, s (two
/// program cycles unless the config says otherwise).
pub(crate) fn start_twin(
    twin: Engine,
    plan: &SignalPlan,
    end_s: u32,
    config: &LookaheadConfig,
) -> Result<(DecisionLoop<Engine>, u32), SimError> {
    let mut twin = DecisionLoop::new(twin, plan, end_s);
    twin.join_program()?;
    Ok((twin, config.horizon_s.unwrap_or(2 * plan.cycle_s()).max(1)))
}

/// Lookahead control: at each green start, the candidate green with the least halting over
/// the horizon, the later greens by the base controller.
pub struct Lookahead {
    shadow: DecisionLoop<Engine>,
    base: BaseFactory,
    base_name: String,
    config: LookaheadConfig,
    horizon_s: u32,
    /// The green chosen at the last decision, not yet run on the shadow.
    pending_s: Option<u32>,
    stats: LookaheadStats,
    error: Option<SimError>,
}

impl Lookahead {
    /// A lookahead over `shadow`: a native engine built exactly as the real run's simulator
    /// (same scenario, departures, seed and begin; at least the readings the base controller
    /// needs), run until `end_s` under `plan`.
    pub fn new(
        shadow: Engine,
        plan: &SignalPlan,
        end_s: u32,
        base: BaseFactory,
        config: LookaheadConfig,
    ) -> Result<Lookahead, SimError> {
        let base_name = base().name();
        let (shadow, horizon_s) = start_twin(shadow, plan, end_s, &config)?;
        Ok(Lookahead {
            shadow,
            base,
            base_name,
            config,
            horizon_s,
            pending_s: None,
            stats: LookaheadStats::default(),
            error: None,
        })
    }

    /// What the lookahead did so far.
    pub fn stats(&self) -> LookaheadStats {
        self.stats
    }

    /// The first failure of the shadow, if any (the base controller decided from then on).
    pub fn error(&self) -> Option<&SimError> {
        self.error.as_ref()
    }

    /// Brings the shadow to the decision's moment by running the green chosen last.
    fn catch_up(&mut self, d: &Decision<'_>) -> Result<bool, SimError> {
        if let Some(g) = self.pending_s.take() {
            self.shadow.run_green(f64::from(g), "the lookahead")?;
        }
        let at = self.shadow.decision();
        Ok(at.time_s == d.time_s && at.phase == d.phase)
    }
}

impl Controller for Lookahead {
    fn name(&self) -> String {
        match self.config.arrivals {
            Arrivals::Clairvoyant => "lookahead-clairvoyant".into(),
            Arrivals::Sampled { .. } => "lookahead-sampled".into(),
        }
    }

    fn green_s(&mut self, d: &Decision<'_>) -> f64 {
        let fallback = |me: &mut Lookahead| (me.base)().green_s(d);
        if self.error.is_some() {
            return fallback(self);
        }
        match self.catch_up(d) {
            Ok(true) => {}
            Ok(false) => {
                self.stats.out_of_step += 1;
                return fallback(self);
            }
            Err(e) => {
                self.error = Some(e);
                return fallback(self);
            }
        }
        let now = self.shadow.simulator().time_s();
        let search = Search {
            shadow: &self.shadow,
            base: &self.base,
            window_end_s: now
                .saturating_add(self.horizon_s)
                .min(self.shadow.horizon_s()),
            arrivals: self.config.arrivals,
            terminal_s: self.config.terminal_s,
        };
        match search.best(self.config.coarse_step_s) {
            Ok(found) => {
                self.stats.decisions += 1;
                self.stats.rollouts += found.rollouts;
                self.stats.rollout_sim_s += found.sim_s;
                self.pending_s = Some(found.green_s);
                f64::from(found.green_s)
            }
            Err(e) => {
                self.error = Some(e);
                fallback(self)
            }
        }
    }

    fn sensors(&self) -> Sensors {
        // the real run's readings are read only if the shadow fails and the base decides
        (self.base)().sensors()
    }
}

impl std::fmt::Debug for Lookahead {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Lookahead")
            .field("base", &self.base_name)
            .field("config", &self.config)
            .field("horizon_s", &self.horizon_s)
            .field("stats", &self.stats)
            .finish()
    }
}
