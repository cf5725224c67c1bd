//! The best learned controller against every other (`reproduce`'s comparison for issue 14):
//! `train --preset best` trained once on the average weekday ×1 and evaluated on every case of
//! experiments 1–3, beside the study's PPO (both reward forms), every classical controller —
//! tuned on the average weekday as `evaluate --baselines all` tunes them — the deployable
//! lookahead (the sampled second-by-second one, the preset's teacher) and the floor (the
//! clairvoyant lookahead). Every controller's margin is taken against the best classical
//! controller of its case on the same seeds (the lookaheads may run on fewer).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{Context, Result};
use greentime_control::{Controller, GapActuated};
use greentime_lookahead::{Arrivals, BaseFactory, LookaheadConfig};
use greentime_rl::Policy;
use serde::Serialize;
use serde_json::{Value, json};

use crate::baselines::{self, Tuned};
use crate::evaluate::{ControllerRuns, NamedController, evaluate_controllers, load_controller};
use crate::output::write_atomic;
use crate::policy_controller::PolicyController;
use crate::run::{Backend, Inputs};
use crate::train::{TrainSplit, train};

/// The learned controller's name in the tables.
pub const LEARNED: &str = "learned (preset best)";
/// The study's PPO with its own reward form.
pub const STUDY_FORM: &str = "ppo (study form)";
/// The deployable lookahead's name in the tables.
pub const SAMPLED: &str = "lookahead-sampled (per second)";
/// The floor's name in the tables (as `evaluate --baselines all` names it).
pub const FLOOR: &str = "floor (lookahead-clairvoyant)";
/// Futures the sampled lookahead prices each option against (the preset's teacher's).
pub const SAMPLED_FUTURES: u32 = 8;
/// The sampled lookahead's window, s (the preset's teacher's).
pub const SAMPLED_WINDOW_S: u32 = 120;

/// What a row is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Kind {
    /// A trained policy.
    Learned,
    /// A classical controller (what the margins are taken against).
    Classical,
    /// A lookahead controller: the deployable one or the floor.
    Lookahead,
}

/// One controller of a case, with the seeds it ran on.
#[derive(Debug, Clone)]
pub struct Contender {
    /// What it is.
    pub kind: Kind,
    /// The seeds of its runs, in order.
    pub seeds: Vec<u64>,
    /// Its runs.
    pub runs: ControllerRuns,
}

impl Contender {
    /// The row's name.
    pub fn name(&self) -> &str {
        &self.runs.controller
    }

    /// Mean delay over its seeds, s/veh.
    pub fn mean_delay_s(&self) -> f64 {
        self.runs.mean_delay_s()
    }

    /// Mean delay over `seeds` (each of which it ran on), s/veh.
    fn mean_delay_on(&self, seeds: &[u64]) -> Option<f64> {
        let mut sum = 0.0;
        for s in seeds {
            let at = self.seeds.iter().position(|x| x == s)?;
            sum += self.runs.runs[at].metrics.delay_s_per_veh;
        }
        Some(sum / seeds.len() as f64)
    }
}

/// One case: every contender on one day and demand.
#[derive(Debug, Clone)]
pub struct ContenderCase {
    /// The case's label, e.g. `weekday ×1 (exp. 1)`.
    pub label: String,
    /// Its key in `results.json`, e.g. `x1` or `fri`.
    pub key: String,
    /// The learned controllers, the classical ones, the lookaheads, in table order.
    pub contenders: Vec<Contender>,
}

impl ContenderCase {
    /// The contender named `name`.
    pub fn get(&self, name: &str) -> Option<&Contender> {
        self.contenders.iter().find(|c| c.name() == name)
    }

    /// The classical controller with the least mean delay.
    pub fn best_classical(&self) -> &Contender {
        self.contenders
            .iter()
            .filter(|c| c.kind == Kind::Classical)
            .min_by(|a, b| a.mean_delay_s().total_cmp(&b.mean_delay_s()))
            .expect("every case runs the classical controllers")
    }

    /// `c`'s mean delay against the best classical controller's on `c`'s seeds, as a
    /// fraction (−0.03: 3% less delay).
    pub fn margin(&self, c: &Contender) -> f64 {
        let best = self
            .best_classical()
            .mean_delay_on(&c.seeds)
            .expect("the classical controllers run on every seed");
        (c.mean_delay_s() - best) / best
    }
}

/// The comparison on every case.
#[derive(Debug, Clone)]
pub struct Contenders {
    /// The learned controller's policy directory.
    pub policy_dir: PathBuf,
    /// Its training's time split (none when an earlier run's policy was reused).
    pub training: Option<TrainSplit>,
    /// The classical controllers' tuned parameters.
    pub tuned: Tuned,
    /// The seeds the lookaheads ran on.
    pub lookahead_seeds: Vec<u64>,
    /// Experiments 1–3 on the study's backend.
    pub cases: Vec<ContenderCase>,
    /// Experiments 1 and 2 on SUMO (with `--confirm-on-sumo`).
    pub sumo: Vec<ContenderCase>,
}

/// Trains the preset on `inputs` with training seed 0 into `dir` (`quick`: a smoke run's short
/// version), or reuses the policy an earlier run trained there with the same configuration.
/// Returns the time split of the training (none when reused).
pub fn train_preset(
    inputs: &Inputs,
    dir: &Path,
    quick: Option<crate::experiments::Settings>,
) -> Result<Option<TrainSplit>> {
    let mut spec = crate::preset::best(inputs.clone(), 0, dir.to_path_buf());
    if let Some(s) = quick {
        spec.inputs.horizon_s = s.horizon_s;
        spec.ppo.total_timesteps = s.timesteps;
        spec.ppo.n_steps = s.n_steps;
        spec.ppo.batch_size = (s.n_steps / 2).max(1);
        spec.checkpoint_every = s.timesteps / 2;
        if let Some(d) = &mut spec.dagger {
            d.iterations = 1;
        }
        if let Some(i) = &mut spec.imitate {
            i.days = 1;
        }
    }
    let wanted = json!({"metadata": crate::train::metadata(&spec), "ppo": spec.ppo});
    let stamp = dir.join("reproduce-job.json");
    let reused = std::fs::read_to_string(&stamp)
        .ok()
        .and_then(|t| serde_json::from_str::<Value>(&t).ok())
        == Some(wanted.clone())
        && dir.join("manifest.json").exists();
    if reused {
        return Ok(None);
    }
    let outcome = train(&spec).context("training the best preset")?;
    write_atomic(&stamp, serde_json::to_string_pretty(&wanted)?.as_bytes())?;
    Ok(Some(outcome.split))
}

/// What one case is evaluated with.
pub struct CaseSpec<'a> {
    /// The case's label.
    pub label: String,
    /// Its key in `results.json`.
    pub key: String,
    /// Its day and demand.
    pub inputs: Inputs,
    /// Runs this case already has on the same backend and seeds (the study's PPO and
    /// baselines), reused rather than run again: every run named `ppo…` is learned, every other
    /// classical.
    pub reuse: &'a [ControllerRuns],
}

/// The policies and settings shared by the cases.
pub struct Setup<'a> {
    /// The learned controller's policy directory.
    pub policy_dir: &'a Path,
    /// The study's PPO trained with its own reward form.
    pub study_form: &'a Policy,
    /// The classical controllers' parameters.
    pub tuned: Tuned,
    /// The evaluation seeds.
    pub seeds: &'a [u64],
    /// The lookaheads' seeds (some of `seeds`).
    pub lookahead_seeds: &'a [u64],
}

/// Every contender on one case, on `backend`.
pub fn evaluate_case(
    setup: &Setup<'_>,
    case: &CaseSpec<'_>,
    backend: Backend,
    sumo_bin: Option<&PathBuf>,
) -> Result<ContenderCase> {
    let inputs = &case.inputs;
    let learned = load_controller(setup.policy_dir, inputs, LEARNED)?;
    let mut todo: Vec<NamedController> = vec![(LEARNED.into(), policy_factory(learned))];
    let have = |name: &str| case.reuse.iter().any(|r| r.controller == name);
    if !have(STUDY_FORM) {
        let sf = PolicyController::duration(setup.study_form.clone(), STUDY_FORM);
        todo.push((STUDY_FORM.into(), policy_factory(sf)));
    }
    for (name, make) in baselines::all(inputs, setup.tuned)? {
        if !have(&name) && name != FLOOR && !name.starts_with("lookahead") {
            todo.push((name, make));
        }
    }
    let mut fresh = evaluate_controllers(&todo, inputs, setup.seeds, backend, sumo_bin, None)?;
    let lookaheads = evaluate_controllers(
        &lookaheads(inputs, setup.tuned.max_gap_s),
        inputs,
        setup.lookahead_seeds,
        backend,
        sumo_bin,
        None,
    )?;
    let learned_first = fresh.remove(0);
    let kind = |name: &str| {
        if name.starts_with("ppo") || name == LEARNED {
            Kind::Learned
        } else {
            Kind::Classical
        }
    };
    let mut all: Vec<ControllerRuns> = vec![learned_first];
    all.extend(case.reuse.iter().cloned());
    all.extend(fresh);
    // the learned rows first, then the classical ones in the order they came
    all.sort_by_key(|r| kind(&r.controller) != Kind::Learned);
    let mut contenders: Vec<Contender> = all
        .into_iter()
        .map(|runs| Contender {
            kind: kind(&runs.controller),
            seeds: setup.seeds.to_vec(),
            runs,
        })
        .collect();
    contenders.extend(lookaheads.into_iter().map(|runs| Contender {
        kind: Kind::Lookahead,
        seeds: setup.lookahead_seeds.to_vec(),
        runs,
    }));
    Ok(ContenderCase {
        label: case.label.clone(),
        key: case.key.clone(),
        contenders,
    })
}

/// A factory of copies of a policy controller.
fn policy_factory(p: PolicyController) -> crate::evaluate::ControllerFactory {
    crate::evaluate::any_seed(move || Box::new(p.clone()))
}

/// The deployable lookahead (sampled futures, second by second: the preset's teacher) and the
/// floor (clairvoyant, each green's length), both over gap-actuation with `max_gap_s`.
fn lookaheads(inputs: &Inputs, max_gap_s: f64) -> Vec<NamedController> {
    let base: BaseFactory = Arc::new(move || Box::new(GapActuated { max_gap_s }));
    let (i, b) = (inputs.clone(), base.clone());
    let sampled: crate::evaluate::ControllerFactory = Box::new(move |seed| {
        let config = LookaheadConfig {
            arrivals: Arrivals::Sampled {
                futures: SAMPLED_FUTURES,
                seed: 0,
            },
            horizon_s: Some(SAMPLED_WINDOW_S),
            ..LookaheadConfig::default()
        };
        let la = crate::lookahead::extend_lookahead(&i, seed, b.clone(), config)?;
        Ok(Box::new(la) as Box<dyn Controller>)
    });
    let i = inputs.clone();
    let floor: crate::evaluate::ControllerFactory = Box::new(move |seed| {
        let la = crate::lookahead::lookahead(&i, seed, base.clone(), LookaheadConfig::default())?;
        Ok(Box::new(la) as Box<dyn Controller>)
    });
    vec![(SAMPLED.into(), sampled), (FLOOR.into(), floor)]
}

#[cfg(test)]
mod tests {
    use super::*;
    use greentime_control::DayRun;
    use greentime_simulator::Metrics;

    fn runs(name: &str, delays: &[f64]) -> ControllerRuns {
        ControllerRuns {
            controller: name.into(),
            runs: delays
                .iter()
                .map(|&d| DayRun {
                    metrics: Metrics {
                        delay_s_per_veh: d,
                        queue_veh: 0.0,
                        throughput_veh: 0.0,
                        co2_g_per_veh: 0.0,
                        fuel_g_per_veh: 0.0,
                        mean_green_s: 0.0,
                        decisions: 0.0,
                        sim_seconds: 0.0,
                        wall_seconds: 0.0,
                    },
                    hourly: Vec::new(),
                    greens: Vec::new(),
                })
                .collect(),
        }
    }

    #[test]
    fn margins_are_against_the_best_classical_controller_on_the_same_seeds() {
        let c = |kind, seeds: &[u64], name, d: &[f64]| Contender {
            kind,
            seeds: seeds.to_vec(),
            runs: runs(name, d),
        };
        let case = ContenderCase {
            label: "x".into(),
            key: "x".into(),
            contenders: vec![
                c(Kind::Learned, &[0, 1], LEARNED, &[19.0, 19.0]),
                // a learned row below every classical one is not the best classical
                c(Kind::Learned, &[0, 1], "ppo", &[10.0, 10.0]),
                c(Kind::Classical, &[0, 1], "gap", &[20.0, 22.0]),
                c(Kind::Classical, &[0, 1], "webster", &[21.0, 21.5]),
                c(Kind::Lookahead, &[1], FLOOR, &[19.8]),
            ],
        };
        // gap-actuated's mean (21.0) beats webster's (21.25)
        assert_eq!(case.best_classical().name(), "gap");
        assert!((case.margin(case.get(LEARNED).unwrap()) - (19.0 - 21.0) / 21.0).abs() < 1e-12);
        // the floor ran on seed 1 only: against gap-actuated's 22.0 there, not its mean
        assert!((case.margin(case.get(FLOOR).unwrap()) - (19.8 - 22.0) / 22.0).abs() < 1e-12);
    }
}
