//! `reproduce`: the study's experiments 1-4 and experiment 5 (sensing faults) with their report, tables and figures.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use crate::args::BackendArgs;
use crate::inputs::parse_seeds;

#[derive(Debug, Clone, Args)]
pub struct ReproduceArgs {
    /// Directory for the report, figures, data and policies.
    #[arg(long, default_value = "results")]
    pub out: PathBuf,
    /// The whole pipeline on a 2-h horizon with a few training steps (a smoke run).
    #[arg(long)]
    pub quick: bool,
    /// Trainings per policy, with seeds 0..N (the spread across training seeds is reported).
    #[arg(long, default_value_t = 1, value_parser = crate::inputs::parse_u64, allow_hyphen_values = true)]
    pub train_seeds: u64,
    #[arg(long, default_value = "0-4", value_parser = parse_seeds, allow_hyphen_values = true)]
    pub eval_seeds: std::vec::Vec<u64>,
    /// The seeds the lookahead controllers and the floor run on (some of --eval-seeds; each
    /// takes about half a minute per day; margins are taken on the same seeds) [default: the
    /// first evaluation seed].
    #[arg(long, value_parser = parse_seeds, allow_hyphen_values = true)]
    pub lookahead_seeds: Option<std::vec::Vec<u64>>,
    #[command(flatten)]
    pub backend: BackendArgs,
    /// Re-evaluate experiments 1 and 2 on SUMO and set them side by side.
    #[arg(long)]
    pub confirm_on_sumo: bool,
}

pub fn reproduce_cmd(args: &ReproduceArgs) -> Result<()> {
    let spec = greentime_study::reproduce::ReproduceSpec {
        out: args.out.clone(),
        quick: args.quick,
        train_seeds: args.train_seeds,
        eval_seeds: args.eval_seeds.clone(),
        backend: args.backend.backend,
        confirm_on_sumo: args.confirm_on_sumo,
        sumo_bin: args.backend.sumo_bin.clone(),
        lookahead_seeds: args
            .lookahead_seeds
            .clone()
            .unwrap_or_else(|| args.eval_seeds.iter().take(1).copied().collect()),
    };
    let report = greentime_study::reproduce::reproduce(&spec)?;
    outln!("wrote {}", report.display())?;
    Ok(())
}
