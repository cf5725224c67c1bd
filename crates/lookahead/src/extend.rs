//! [`ExtendLookahead`]: lookahead control second by second. Each green runs its minimum; then,
//! every second, the twin is forked twice — end the green now, or hold it one more second
//! (after which the base controller decides its extensions) — the base controller runs the
//! later greens until the window ends, and the cheaper option is taken. Gap-actuation's
//! reactivity, with the model's foresight.

use greentime_control::{Controller, Decision, DecisionLoop, GreenRun};
use greentime_engine::Engine;
use greentime_scenario::SignalPlan;
use greentime_simulator::{Sensors, SimError, Simulator};

use crate::controller::{BaseFactory, LookaheadStats, start_twin};
use crate::search::{Arrivals, LookaheadConfig};

/// Lookahead control of each second of a green after its minimum.
pub struct ExtendLookahead {
    twin: DecisionLoop<Engine>,
    green: Option<GreenRun>,
    base: BaseFactory,
    config: LookaheadConfig,
    horizon_s: u32,
    stats: LookaheadStats,
    error: Option<SimError>,
}

/// The two options at a second of a green.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Option2 {
    End,
    Hold,
}

impl ExtendLookahead {
    /// A second-by-second lookahead over `twin` (built exactly as the real run's simulator,
    /// with at least the base controller's readings), until `end_s` under `plan`.
    pub fn new(
        twin: Engine,
        plan: &SignalPlan,
        end_s: u32,
        base: BaseFactory,
        config: LookaheadConfig,
    ) -> Result<ExtendLookahead, SimError> {
        let (twin, horizon_s) = start_twin(twin, plan, end_s, &config)?;
        Ok(ExtendLookahead {
            twin,
            green: None,
            base,
            horizon_s,
            config,
            stats: LookaheadStats::default(),
            error: None,
        })
    }

    /// What the lookahead did so far (a decision per second asked).
    pub fn stats(&self) -> LookaheadStats {
        self.stats
    }

    /// The first failure of the twin, if any (the base controller decided from then on).
    pub fn error(&self) -> Option<&SimError> {
        self.error.as_ref()
    }

    fn futures(&self) -> u32 {
        self.config.arrivals.futures()
    }

    /// The mean cost of `option` over the futures.
    fn cost(&self, green: &GreenRun, option: Option2) -> Result<f64, SimError> {
        let now = self.twin.simulator().time_s();
        let end = now
            .saturating_add(self.horizon_s)
            .min(self.twin.horizon_s());
        let mut sum = 0.0;
        for k in 0..self.futures() {
            let mut fork = self.twin.fork(end);
            // the same futures for both options (common random numbers)
            self.config.arrivals.face(&mut fork, k);
            sum += rollout(
                fork,
                green.clone(),
                &self.base,
                option,
                self.config.terminal_s,
            )?;
        }
        Ok(sum / f64::from(self.futures()))
    }

    fn decide(&mut self, d: &Decision<'_>) -> Result<bool, SimError> {
        let hold = self.advise(d)?;
        self.follow(hold)?;
        Ok(hold)
    }

    /// What the lookahead would do at this second of the green (`d`, the real run's decision):
    /// hold it? The twin is left where it is; [`ExtendLookahead::follow`] then applies what the
    /// run did (so a learner can drive while the lookahead labels its states).
    pub fn advise(&mut self, d: &Decision<'_>) -> Result<bool, SimError> {
        let (end, hold) = self.option_costs(d)?;
        Ok(hold < end)
    }

    /// The mean costs (network halting vehicle-seconds over the window) of ending the green
    /// now and of holding it, at this second of the green (`d`); the twin is left where it is.
    pub fn option_costs(&mut self, d: &Decision<'_>) -> Result<(f64, f64), SimError> {
        let Some(green) = self.green.as_ref() else {
            return Err(SimError::Invalid("asked to extend before a green".into()));
        };
        let at = self.twin.decision_in(green);
        if at.time_s != d.time_s || at.phase != d.phase || at.green_elapsed_s != d.green_elapsed_s {
            self.stats.out_of_step += 1;
            return Err(SimError::Invalid("the twin is out of step".into()));
        }
        let (end, hold) = (
            self.cost(green, Option2::End)?,
            self.cost(green, Option2::Hold)?,
        );
        self.stats.decisions += 1;
        self.stats.rollouts += 2 * u64::from(self.futures());
        Ok((end, hold))
    }

    /// Applies to the twin what the run did at this second: held the green one more second,
    /// or ended it (the twin then ends it at the next green's start, with the run).
    pub fn follow(&mut self, hold: bool) -> Result<(), SimError> {
        if hold {
            let Some(mut green) = self.green.take() else {
                return Err(SimError::Invalid("asked to hold before a green".into()));
            };
            self.twin.hold_green(&mut green)?;
            self.green = Some(green);
        }
        Ok(())
    }
}

/// Runs `option` on `fork` from inside `green`, then the base controller until the fork's
/// horizon; returns the network's halting vehicle-seconds from now on, plus `terminal_s` for
/// each vehicle halting at the horizon.
fn rollout(
    mut fork: DecisionLoop<Engine>,
    mut green: GreenRun,
    base: &BaseFactory,
    option: Option2,
    terminal_s: f64,
) -> Result<f64, SimError> {
    let mut base: Box<dyn Controller + Send> = base();
    let before = green.interval().network_halting_veh_s;
    if option == Option2::Hold {
        fork.hold_green(&mut green)?;
        while fork.may_extend(&green) && base.extend(&fork.decision_in(&green)) {
            fork.hold_green(&mut green)?;
        }
    }
    let mut cost = fork.end_green(green)?.network_halting_veh_s - before;
    let who = "the lookahead's base controller";
    while !fork.done() {
        let g = base.green_s(&fork.decision());
        cost += fork
            .run_green_with(g, who, |d| base.extend(d))?
            .network_halting_veh_s;
    }
    Ok(cost + crate::search::terminal_cost(&fork, terminal_s))
}

impl Controller for ExtendLookahead {
    fn name(&self) -> String {
        match self.config.arrivals {
            Arrivals::Clairvoyant => "lookahead-extend-clairvoyant".into(),
            Arrivals::Sampled { .. } => "lookahead-extend-sampled".into(),
        }
    }

    fn green_s(&mut self, d: &Decision<'_>) -> f64 {
        let min_s = d.phase_plan().min_green_s;
        if self.error.is_none() {
            // the real run ended the last green: so does the twin; then both run the minimum
            let step = (|| -> Result<(), SimError> {
                if let Some(g) = self.green.take() {
                    self.twin.end_green(g)?;
                }
                self.green = Some(self.twin.start_green(f64::from(min_s), "the lookahead")?);
                Ok(())
            })();
            if let Err(e) = step {
                self.error = Some(e);
            }
        }
        f64::from(min_s)
    }

    fn extend(&mut self, d: &Decision<'_>) -> bool {
        if self.error.is_none() {
            match self.decide(d) {
                Ok(hold) => return hold,
                Err(e) => self.error = Some(e),
            }
        }
        (self.base)().extend(d)
    }

    fn sensors(&self) -> Sensors {
        (self.base)().sensors()
    }
}
