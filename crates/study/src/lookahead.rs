//! The lookahead controllers of a run: the shadow a [`Lookahead`] searches on is the run's own
//! native twin — the same scenario, demand and seed — so that with clairvoyant futures its
//! rollouts see exactly what the run will (on the native backend; on SUMO the twin's arrivals
//! are still the run's, its dynamics the native engine's).

use anyhow::Result;
use greentime_lookahead::{Arrivals, BaseFactory, Lookahead, LookaheadConfig};
use greentime_scenario::mix_seed;

use crate::run::Inputs;

/// A lookahead for the run of `inputs` with `seed`, its later greens by `base`. A sampled
/// lookahead's draws are seeded from the run's seed (they never repeat the true future).
pub fn lookahead(
    inputs: &Inputs,
    seed: u64,
    base: BaseFactory,
    config: LookaheadConfig,
) -> Result<Lookahead> {
    let (twin, config) = twin_of(inputs, seed, &base, config)?;
    Ok(Lookahead::new(
        twin,
        &inputs.scenario.signal,
        inputs.horizon_s,
        base,
        config,
    )?)
}

/// The run's twin, with the base's readings, and the config with its sampling seeded from the
/// run's seed (the draws never repeat the true future).
fn twin_of(
    inputs: &Inputs,
    seed: u64,
    base: &BaseFactory,
    mut config: LookaheadConfig,
) -> Result<(greentime_engine::Engine, LookaheadConfig)> {
    if let Arrivals::Sampled { seed: s, .. } = &mut config.arrivals {
        *s = mix_seed(seed, 0x5a4d_504c);
    }
    Ok((inputs.engine(seed, base().sensors())?, config))
}

/// A second-by-second lookahead ([`greentime_lookahead::ExtendLookahead`]) for the run of
/// `inputs` with `seed`, seeded as [`lookahead`] is.
pub fn extend_lookahead(
    inputs: &Inputs,
    seed: u64,
    base: BaseFactory,
    config: LookaheadConfig,
) -> Result<greentime_lookahead::ExtendLookahead> {
    let (twin, config) = twin_of(inputs, seed, &base, config)?;
    Ok(greentime_lookahead::ExtendLookahead::new(
        twin,
        &inputs.scenario.signal,
        inputs.horizon_s,
        base,
        config,
    )?)
}
