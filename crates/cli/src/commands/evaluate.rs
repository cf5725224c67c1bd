//! `evaluate`: a trained policy next to fixed-time and actuated on the same seeds, or next to
//! every baseline (`--baselines all`).

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use greentime_simulator::Metric;
use greentime_study::PolicyController;
use greentime_study::baselines;
use greentime_study::evaluate::{
    NamedController, any_seed, evaluate, evaluate_controllers, load_policy, summary,
};
use greentime_study::output::{OutputDir, provenance};
use greentime_study::policy_controller::ActionMode;
use indicatif::{ProgressBar, ProgressStyle};

use crate::args::{BackendArgs, Format};
use crate::inputs::{ScenarioArgs, parse_seeds};
use crate::out;

/// Which baselines `evaluate` runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum BaselinesArg {
    /// Fixed-time and actuated (the study's).
    Study,
    /// Every classical controller tuned, Webster, the lookaheads and the floor.
    All,
}

#[derive(Debug, Clone, Args)]
pub struct EvaluateArgs {
    #[command(flatten)]
    pub inputs: ScenarioArgs,
    /// Policy directory written by `train`.
    #[arg(long)]
    pub policy: PathBuf,
    #[arg(long, default_value = "0-4", value_parser = parse_seeds, allow_hyphen_values = true)]
    pub seeds: std::vec::Vec<u64>,
    #[command(flatten)]
    pub backend: BackendArgs,
    /// Actuated baseline threshold T.
    #[arg(long, default_value_t = 50.0, allow_negative_numbers = true)]
    pub threshold: f64,
    /// The baselines next to the policy: the study's (fixed-time and actuated with
    /// --threshold), or all: every classical controller with its parameter tuned on the
    /// average weekday (as the tune-* commands do), Webster's plans, the sampled lookahead and
    /// the floor (the clairvoyant lookahead); the lookaheads take minutes per seed.
    #[arg(long, value_enum, default_value = "study")]
    pub baselines: BaselinesArg,
    #[arg(long, value_enum, default_value = "text")]
    pub format: Format,
    /// Also write evaluation.json and evaluation.csv here.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn evaluate_cmd(args: &EvaluateArgs) -> Result<()> {
    if !(args.threshold.is_finite() && args.threshold > 0.0) {
        anyhow::bail!(
            "--threshold: {} is not a positive number of vehicles",
            args.threshold
        );
    }
    let inputs = args.inputs.load()?;
    let (policy, manifest) = load_policy(&args.policy, &inputs)?;
    let policy = PolicyController {
        policy,
        name: "policy".into(),
        action: ActionMode::of_metadata(&manifest.metadata)?,
    };
    let out = args
        .out
        .as_deref()
        .map(|d| OutputDir::prepare(d, &["evaluation.json", "evaluation.csv"]))
        .transpose()?;
    let b = &args.backend;
    let mut tuned = None;
    let results = match args.baselines {
        BaselinesArg::Study => evaluate(
            Some(&policy),
            &inputs,
            &args.seeds,
            b.backend,
            b.sumo_bin.as_ref(),
            args.threshold,
        )?,
        BaselinesArg::All => {
            let bar = ProgressBar::new(baselines::tuning_runs()).with_style(
                ProgressStyle::with_template(
                    "tuning the baselines [{bar:30}] {pos}/{len} runs · ETA {eta}",
                )
                .expect("valid template"),
            );
            let t = baselines::tune(&inputs, Some(&bar))?;
            bar.finish_and_clear();
            tuned = Some(t);
            let mut controllers: Vec<NamedController> = vec![(
                policy.name.clone(),
                any_seed({
                    let p = policy.clone();
                    move || Box::new(p.clone())
                }),
            )];
            controllers.extend(baselines::all(&inputs, t)?);
            let bar = ProgressBar::new((controllers.len() * args.seeds.len()) as u64).with_style(
                ProgressStyle::with_template(
                    "evaluate [{bar:30}] {pos}/{len} runs · {elapsed} · ETA {eta}",
                )
                .expect("valid template"),
            );
            let r = evaluate_controllers(
                &controllers,
                &inputs,
                &args.seeds,
                b.backend,
                b.sumo_bin.as_ref(),
                Some(&bar),
            )?;
            bar.finish_and_clear();
            r
        }
    };
    let mut json = serde_json::Map::new();
    for r in &results {
        json.insert(
            r.controller.clone(),
            serde_json::Value::Object(summary(&r.runs)),
        );
    }
    let keys = Metric::OUTCOMES;
    let width = results
        .iter()
        .map(|r| r.controller.chars().count())
        .max()
        .unwrap_or(0)
        .max(10);
    let mut table = format!(
        "{} on {}, seeds {:?}, {} backend\n{:<width$}",
        args.policy.display(),
        inputs.demand_label(),
        args.seeds,
        b.backend,
        "controller"
    );
    for k in keys {
        let _ = write!(table, " {k:>22}");
    }
    table.push('\n');
    let mut csv = String::from("controller,metric,mean,std\n");
    for r in &results {
        let s = summary(&r.runs);
        let _ = write!(table, "{:<width$}", r.controller);
        for k in keys {
            let (m, sd) = (
                s[k.name()].as_f64().unwrap_or(f64::NAN),
                s[&format!("{k}_std")].as_f64().unwrap_or(f64::NAN),
            );
            let _ = write!(table, " {:>14.2} ± {:<5.2}", m, sd);
            let _ = writeln!(csv, "{},{k},{m},{sd}", r.controller);
        }
        table.push('\n');
    }
    let json = serde_json::Value::Object(json);
    match args.format {
        Format::Json => outln!("{}", serde_json::to_string(&json)?)?,
        Format::Text => out::print(&table)?,
    }
    if let Some(out) = &out {
        let provenance = provenance(
            "evaluate",
            Some(&inputs),
            serde_json::json!({
                "controllers": results.iter().map(|r| r.controller.clone()).collect::<Vec<_>>(),
                "policy": args.policy,
                "policy_weights_fnv1a64": manifest.weights.fnv1a64,
                "actuated_threshold_veh": args.threshold,
                "backend": b.backend,
                "seeds": args.seeds,
            }),
        );
        let mut provenance = provenance;
        if let Some(t) = tuned {
            provenance["tuned"] = serde_json::to_value(t)?;
        }
        let mut json = json;
        json["provenance"] = provenance.clone();
        out.write_all(
            &[
                ("evaluation.json", serde_json::to_vec_pretty(&json)?),
                ("evaluation.csv", csv.into_bytes()),
            ],
            &provenance,
        )?;
    }
    Ok(())
}
