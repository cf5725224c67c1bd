//! One module per subcommand (`tune` serves `tune-actuated`, `tune-max-pressure` and
//! `tune-gap-actuated`).

pub mod bench;
pub mod bench_serve;
pub mod evaluate;
pub mod export_sumo;
pub mod field;
pub mod learning_curve;
pub mod reproduce;
pub mod saturation_flow;
pub mod scenario;
pub mod select;
pub mod serve;
pub mod simulate;
pub mod train;
pub mod tune;
pub mod validate;
