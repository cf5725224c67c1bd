//! Selecting a policy by its delay on validation seeds: every checkpoint of every training run
//! given (e.g. one per training seed) is evaluated on seeds apart from the evaluation seeds,
//! and the one with the least mean delay is kept. PPO can improve and then collapse (to minimum
//! greens, say) with nothing in its losses warning; the last checkpoint is then not the best.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use greentime_control::Controller;
use serde::Serialize;

use crate::evaluate::{NamedController, any_seed, evaluate_controllers, load_controller};
use crate::run::{Backend, Inputs, mean_std};

/// Checkpoints of a training run: `dir/checkpoints/step-N` in step order.
pub fn checkpoints(dir: &Path) -> Result<Vec<(u64, PathBuf)>> {
    let parent = dir.join("checkpoints");
    let mut out: Vec<(u64, PathBuf)> = std::fs::read_dir(&parent)
        .with_context(|| {
            format!(
                "{}: no checkpoints/ folder; give a directory written by `greentime train`",
                dir.display()
            )
        })?
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let name = e.file_name().into_string().ok()?;
            let steps: u64 = name.strip_prefix("step-")?.parse().ok()?;
            e.path()
                .join("manifest.json")
                .is_file()
                .then(|| (steps, e.path()))
        })
        .collect();
    out.sort();
    if out.is_empty() {
        anyhow::bail!("{}: checkpoints/ holds no checkpoint", parent.display());
    }
    Ok(out)
}

/// One checkpoint's validation result.
#[derive(Debug, Clone, Serialize)]
pub struct CheckpointScore {
    /// The checkpoint's directory.
    pub dir: PathBuf,
    /// The training run it belongs to.
    pub run: PathBuf,
    /// Training steps at the checkpoint.
    pub steps: u64,
    /// Mean delay over the validation seeds, s/veh.
    pub delay_s_per_veh: f64,
    /// Its sample standard deviation over the seeds.
    pub delay_std: f64,
}

/// What a selection found.
#[derive(Debug, Clone, Serialize)]
pub struct Selection {
    /// Every checkpoint scored, runs in the order given, steps in order.
    pub scores: Vec<CheckpointScore>,
    /// Index into `scores` of the least validation delay (ties: the earlier).
    pub best: usize,
    /// Each run's best validation delay (the spread over training seeds), in the order given.
    pub best_per_run: Vec<f64>,
}

/// Scores every checkpoint of `runs` on `validation_seeds` (native engine) and picks the best.
/// The validation seeds must be apart from `evaluation_seeds`: a policy selected on the seeds
/// it is then evaluated on would be measured on its own selection.
pub fn select(
    runs: &[PathBuf],
    inputs: &Inputs,
    validation_seeds: &[u64],
    evaluation_seeds: &[u64],
) -> Result<Selection> {
    if let Some(s) = validation_seeds
        .iter()
        .find(|s| evaluation_seeds.contains(s))
    {
        anyhow::bail!(
            "validation seed {s} is also an evaluation seed ({evaluation_seeds:?}); choose validation seeds apart from them, e.g. 100-104"
        );
    }
    if validation_seeds.is_empty() {
        anyhow::bail!("no validation seed given");
    }
    if runs.is_empty() {
        anyhow::bail!("no training run given; give the directories `greentime train` wrote");
    }
    let mut found = Vec::new();
    for run in runs {
        for (steps, dir) in checkpoints(run)? {
            found.push((run.clone(), steps, dir));
        }
    }
    let mut controllers: Vec<NamedController> = Vec::new();
    for (_, _, dir) in &found {
        let c = load_controller(dir, inputs, "candidate")?;
        controllers.push((
            dir.display().to_string(),
            any_seed(move || Box::new(c.clone()) as Box<dyn Controller>),
        ));
    }
    let results = evaluate_controllers(
        &controllers,
        inputs,
        validation_seeds,
        Backend::Native,
        None,
        None,
    )?;
    let scores: Vec<CheckpointScore> = found
        .into_iter()
        .zip(&results)
        .map(|((run, steps, dir), r)| {
            let delays: Vec<f64> = r.runs.iter().map(|d| d.metrics.delay_s_per_veh).collect();
            let (delay_s_per_veh, delay_std) = mean_std(&delays);
            CheckpointScore {
                dir,
                run,
                steps,
                delay_s_per_veh,
                delay_std,
            }
        })
        .collect();
    let best = (0..scores.len())
        .min_by(|&a, &b| {
            scores[a]
                .delay_s_per_veh
                .total_cmp(&scores[b].delay_s_per_veh)
                .then(a.cmp(&b))
        })
        .expect("at least one checkpoint");
    let best_per_run = runs
        .iter()
        .map(|run| {
            scores
                .iter()
                .filter(|s| &s.run == run)
                .map(|s| s.delay_s_per_veh)
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    Ok(Selection {
        scores,
        best,
        best_per_run,
    })
}
