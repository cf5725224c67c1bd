//! `select`: the checkpoint with the least delay on validation seeds, over every checkpoint of
//! the training runs given (e.g. one per training seed), and the spread over those runs.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use greentime_study::mean_std;
use greentime_study::output::{OutputDir, provenance};
use greentime_study::select::select;
use serde_json::json;

use crate::args::Format;
use crate::inputs::{ScenarioArgs, parse_seeds};

/// Options of `select`.
#[derive(Debug, Clone, Args)]
pub struct SelectArgs {
    #[command(flatten)]
    pub inputs: ScenarioArgs,
    /// A training run's directory (written by `train`); repeat for several training seeds.
    #[arg(long = "policy", required = true)]
    pub policies: Vec<PathBuf>,
    /// Validation seeds, apart from the evaluation seeds.
    #[arg(long, default_value = "100-104", value_parser = parse_seeds, allow_hyphen_values = true)]
    pub validation_seeds: std::vec::Vec<u64>,
    /// The evaluation seeds the validation seeds must stay apart from.
    #[arg(long, default_value = "0-4", value_parser = parse_seeds, allow_hyphen_values = true)]
    pub seeds: std::vec::Vec<u64>,
    #[arg(long, value_enum, default_value = "text")]
    pub format: Format,
    /// Copy the selected checkpoint here (a policy directory `evaluate` and `simulate` take),
    /// with selection.json.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// The files of a checkpoint directory.
const POLICY_FILES: [&str; 3] = [
    "manifest.json",
    "policy.safetensors",
    "optimizer.safetensors",
];

pub fn select_cmd(args: &SelectArgs) -> Result<()> {
    let inputs = args.inputs.load()?;
    let mut owned: Vec<&str> = POLICY_FILES.to_vec();
    owned.push("selection.json");
    let out = args
        .out
        .as_deref()
        .map(|d| OutputDir::prepare(d, &owned))
        .transpose()?;
    let sel = select(&args.policies, &inputs, &args.validation_seeds, &args.seeds)?;
    let best = &sel.scores[sel.best];
    let (spread_mean, spread_std) = mean_std(&sel.best_per_run);
    let report = json!({
        "selected": best,
        "validation_seeds": args.validation_seeds,
        "checkpoints": sel.scores,
        "best_per_run_delay_s_per_veh": sel.best_per_run,
        "spread_over_runs": {"mean": spread_mean, "std": spread_std},
    });
    match args.format {
        Format::Json => outln!("{}", serde_json::to_string(&report)?)?,
        Format::Text => {
            outln!(
                "validation on {} seeds {:?}",
                inputs.demand_label(),
                args.validation_seeds
            )?;
            outln!("{:>12} {:>16}  checkpoint", "steps", "delay (s/veh)")?;
            for (i, s) in sel.scores.iter().enumerate() {
                outln!(
                    "{:>12} {:>9.2} ± {:<5.2} {}{}",
                    s.steps,
                    s.delay_s_per_veh,
                    s.delay_std,
                    s.dir.display(),
                    if i == sel.best { "  ← selected" } else { "" }
                )?;
            }
            if sel.best_per_run.len() > 1 {
                outln!(
                    "best per training run: {spread_mean:.2} ± {spread_std:.2} s/veh over {} runs",
                    sel.best_per_run.len()
                )?;
            }
        }
    }
    if let Some(out) = &out {
        let mut files = Vec::new();
        for name in POLICY_FILES {
            let path = best.dir.join(name);
            let bytes =
                std::fs::read(&path).with_context(|| format!("cannot read {}", path.display()))?;
            files.push((name, bytes));
        }
        files.push(("selection.json", serde_json::to_vec_pretty(&report)?));
        let provenance = provenance(
            "select",
            Some(&inputs),
            json!({"validation_seeds": args.validation_seeds, "selected": best.dir}),
        );
        out.write_all(&files, &provenance)?;
        if args.format == Format::Text {
            outln!("wrote {}", out.path().display())?;
        }
    }
    Ok(())
}
