//! # greentime-lookahead
//!
//! Lookahead signal control: at each green start, try every candidate green on a copy of the
//! native engine (a *shadow* of the intersection), let a base controller run the later greens
//! over a horizon, and keep the candidate with the least halting.
//!
//! - `search`: the candidates, coarse then fine, and their costs;
//! - `controller`: [`Lookahead`], a [`greentime_control::Controller`] like any other, which keeps
//!   its shadow in step with the decisions it made;
//! - `extend`: [`ExtendLookahead`], the same second by second: end the green now, or hold it.
//!
//! Two kinds of future ([`Arrivals`]): *clairvoyant* — the shadow is the real run's twin, with
//! its true future arrivals and dawdling, so what it reaches bounds what any controller can
//! under the same phase rules (the *floor*) — and *sampled* — each candidate is tried against
//! futures redrawn from the demand's rates, as a deployable model-predictive controller would
//! (it still knows the vehicles now on the approaches).

#![warn(missing_docs)]

mod controller;
mod extend;
mod search;

pub use controller::{BaseFactory, Lookahead, LookaheadStats};
pub use extend::ExtendLookahead;
pub use search::{Arrivals, LookaheadConfig};
