//! `reproduce`: the study's four experiments, experiment 5 (sensing faults) and the best learned controller against every
//! other ([`crate::contenders`]) on the default scenario, run into typed results
//! ([`Study`], see [`crate::experiments`]) that [`crate::report`] writes as a report to hold against the paper's tables and
//! figures.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use greentime_control::{Actuated, GapActuated, MaxPressure};
use greentime_rl::Policy;
use greentime_scenario::DaySpec;
use indicatif::{ProgressBar, ProgressStyle};

use crate::PolicyController;
use crate::contenders::{CaseSpec, Contenders, Setup, evaluate_case};
use crate::evaluate::{
    ControllerRuns, NamedController, ThresholdRule, any_seed, best_threshold, evaluate,
    evaluate_controllers, grid_search, load_policy, mean_of,
};
use crate::experiments::{
    Ablation, AblationRow, CaseRuns, PublishedCase, Row, Settings, Spread, Study, SumoCase,
};
use crate::figures::Series;
use crate::published;
use crate::run::{Backend, Inputs, mean_std};
use crate::sensing::{SendFactory, run_sensing};
use crate::train_log::{delay_curve, read_log};

/// What to run.
#[derive(Debug, Clone)]
pub struct ReproduceSpec {
    /// The directory of the report, figures, data and policies.
    pub out: PathBuf,
    /// The whole pipeline on a 2-h horizon with a few training steps (a smoke run).
    pub quick: bool,
    /// Trainings per policy (seeds 0..N).
    pub train_seeds: u64,
    /// The evaluation seeds of every case.
    pub eval_seeds: Vec<u64>,
    /// The backend of the experiments.
    pub backend: Backend,
    /// Re-evaluate experiments 1 and 2 on SUMO as well (with the native backend).
    pub confirm_on_sumo: bool,
    /// The sumo binary (default: found as `greentime_sumo` finds it).
    pub sumo_bin: Option<PathBuf>,
    /// The seeds the lookahead controllers and the floor run on (some of `eval_seeds`: they
    /// take tens of seconds per day).
    pub lookahead_seeds: Vec<u64>,
}

impl ReproduceSpec {
    /// The trainings' settings (`quick`: a smoke run's).
    pub fn settings(&self) -> Settings {
        if self.quick {
            Settings {
                timesteps: 2048,
                horizon_s: 2 * 3600,
                n_steps: 512,
            }
        } else {
            Settings {
                timesteps: 500_000,
                horizon_s: 86_400,
                n_steps: 2048,
            }
        }
    }
}

/// Runs everything and writes the report; returns the report's path.
pub fn reproduce(spec: &ReproduceSpec) -> Result<PathBuf> {
    let started = Instant::now();
    // what can fail fast does, before hours of training: SUMO for the confirmation stage,
    // and a folder that takes files
    if let Some(s) = spec
        .lookahead_seeds
        .iter()
        .find(|s| !spec.eval_seeds.contains(s))
    {
        anyhow::bail!(
            "lookahead seed {s} is not an evaluation seed ({:?}): the lookaheads' margins are taken on the seeds the classical controllers ran",
            spec.eval_seeds
        );
    }
    if spec.confirm_on_sumo && spec.backend == Backend::Native {
        greentime_sumo::find_checked_sumo(spec.sumo_bin.as_deref())
            .context("--confirm-on-sumo needs SUMO")?;
    }
    crate::output::OutputDir::prepare(&spec.out, &crate::report::FILES)?;
    let figures = spec.out.join(crate::report::FIGURES);
    std::fs::create_dir_all(&figures)
        .with_context(|| format!("cannot create {}", figures.display()))?;
    let mut study = run_study(spec)?;
    study
        .stages
        .push(("total".into(), started.elapsed().as_secs_f64()));
    crate::report::write(spec, &study)
}

/// Trains the policies and runs the five experiments (and the SUMO confirmation).
pub fn run_study(spec: &ReproduceSpec) -> Result<Study> {
    let s = spec.settings();
    let base = Inputs::default_for(DaySpec::AverageWeekday, 1.0, s.horizon_s);
    let mut stages = Vec::new();
    let trained: Vec<(&'static str, Vec<PathBuf>)> =
        crate::reproduce_train::train_all(spec, &base, &mut stages)?
            .into_iter()
            .map(|(j, d)| (j.name, d))
            .collect();
    let t0 = Instant::now();
    let preset_dir = spec.out.join("policies").join("best-seed0");
    let preset_split =
        crate::contenders::train_preset(&base, &preset_dir, spec.quick.then_some(s))?;
    stages.push((
        "training the best preset".into(),
        t0.elapsed().as_secs_f64(),
    ));
    let dirs_of = |name: &str| -> &[PathBuf] {
        &trained
            .iter()
            .find(|(n, _)| *n == name)
            .expect("known job")
            .1
    };
    let policy = |name: &str, inputs: &Inputs| -> Result<Policy> {
        Ok(load_policy(&dirs_of(name)[0], inputs)?.0)
    };
    let seeds = &spec.eval_seeds;
    // evaluations: exp. 1 (2), exp. 2 (2), exp. 3 (2), exp. 4 (4 variants × 3 scales), SUMO (6)
    let n_evals = 18 + if spec.confirm_on_sumo { 6 } else { 0 };
    let bar = ProgressBar::new(n_evals).with_style(
        ProgressStyle::with_template(
            "reproduce: evaluating [{bar:30}] {pos}/{len} cases · {elapsed} · ETA {eta} · {msg}",
        )
        .expect("valid template"),
    );
    // a policy (named as its table row) next to fixed-time and actuated
    let eval = |p: (&Policy, &str), inputs: &Inputs, backend: Backend| {
        bar.set_message(format!(
            "{} on {} ×{}, seeds {:?}, {backend}",
            p.1, inputs.day, inputs.scale, seeds
        ));
        let r = evaluate(
            Some(&PolicyController::duration(p.0.clone(), p.1)),
            inputs,
            seeds,
            backend,
            spec.sumo_bin.as_ref(),
            50.0,
        );
        bar.inc(1);
        r
    };
    let ppo_row = |runs: &[ControllerRuns], name: &str| -> f64 {
        runs.iter()
            .find(|r| r.controller == name)
            .expect("the policy's row")
            .mean_delay_s()
    };
    // PPO's delay over the training seeds (each seed's policy evaluated on the same seeds),
    // averaged over `cases`
    let spread = |name: &str, cases: &[Inputs]| -> Result<Option<Spread>> {
        let dirs = dirs_of(name);
        if dirs.len() < 2 {
            return Ok(None);
        }
        let mut means = Vec::new();
        for dir in dirs {
            let mut d = 0.0;
            for inputs in cases {
                let p = load_policy(dir, inputs)?.0;
                let runs = evaluate(
                    Some(&PolicyController::duration(p, name)),
                    inputs,
                    seeds,
                    spec.backend,
                    spec.sumo_bin.as_ref(),
                    50.0,
                )?;
                d += ppo_row(&runs, name) / cases.len() as f64;
            }
            means.push(d);
        }
        let (m, sd) = mean_std(&means);
        Ok(Some(Spread {
            policies: dirs.len(),
            mean_delay_s_per_veh: m,
            std_delay_s_per_veh: sd,
        }))
    };

    // ---- experiment 1 ----
    let t0 = Instant::now();
    let full = policy("full", &base)?;
    let study_form = policy("study-form", &base)?;
    let mut exp1 = eval((&full, Row::Ppo.name()), &base, spec.backend)?;
    let sf = eval((&study_form, Row::PpoStudyForm.name()), &base, spec.backend)?;
    let sf = sf
        .into_iter()
        .find(|r| r.controller == Row::PpoStudyForm.name())
        .expect("the study form's row");
    // the study form's row right under PPO's
    exp1.insert(1, sf);
    // the stronger classical baselines, thresholds grid-searched on these data
    let actuated_t = tune_threshold(&base, seeds, ThresholdRule::Actuated)?;
    let pressure_t = tune_threshold(&base, seeds, ThresholdRule::MaxPressure)?;
    let classical = |inputs: &Inputs| -> Result<Vec<ControllerRuns>> {
        bar.set_message(format!(
            "classical baselines on {} ×{}",
            inputs.day, inputs.scale
        ));
        evaluate_controllers(
            &classical_baselines(inputs, actuated_t, pressure_t)?,
            inputs,
            seeds,
            spec.backend,
            spec.sumo_bin.as_ref(),
            None,
        )
    };
    exp1.extend(classical(&base)?);
    let exp1 = CaseRuns {
        label: "weekday ×1 (exp. 1)".into(),
        runs: exp1,
        spread: spread("full", std::slice::from_ref(&base))?,
    };
    stages.push(("experiment 1".into(), t0.elapsed().as_secs_f64()));

    // ---- experiment 2 ----
    let t0 = Instant::now();
    let mut exp2 = Vec::new();
    for (scale, published) in published::EXP2_DELAY_S_PER_VEH {
        let inputs = base.with_day(DaySpec::AverageWeekday, scale);
        let mut runs = eval((&full, Row::Ppo.name()), &inputs, spec.backend)?;
        runs.extend(classical(&inputs)?);
        exp2.push(PublishedCase {
            experiment: 2,
            title: format!("×{scale}"),
            tag: format!("{}", (scale * 100.0).round() as u32),
            key: format!("x{scale}"),
            published,
            inputs: inputs.clone(),
            case: CaseRuns {
                label: format!("weekday ×{scale} (exp. 2)"),
                runs,
                spread: spread("full", std::slice::from_ref(&inputs))?,
            },
        });
    }
    stages.push(("experiment 2".into(), t0.elapsed().as_secs_f64()));

    // ---- experiment 3 ----
    let t0 = Instant::now();
    let mix = policy("weekday-mix", &base)?;
    let mut exp3 = Vec::new();
    for (day, published) in published::EXP3_DELAY_S_PER_VEH {
        let inputs = base.with_day(DaySpec::One(day), 1.0);
        let mut runs = eval((&mix, Row::Ppo.name()), &inputs, spec.backend)?;
        runs.extend(classical(&inputs)?);
        exp3.push(PublishedCase {
            experiment: 3,
            title: day.name().to_string(),
            tag: day.name().to_string(),
            key: day.name().to_string(),
            published,
            inputs: inputs.clone(),
            case: CaseRuns {
                label: format!("{} (exp. 3)", day.name()),
                runs,
                spread: spread("weekday-mix", std::slice::from_ref(&inputs))?,
            },
        });
    }
    stages.push(("experiment 3".into(), t0.elapsed().as_secs_f64()));

    // ---- the best controller against every other (issue 14) ----
    let t0 = Instant::now();
    bar.set_message("the best preset against every controller");
    let tuned = crate::baselines::tune(&base, None)?;
    let setup = Setup {
        policy_dir: &preset_dir,
        study_form: &study_form,
        tuned,
        seeds,
        lookahead_seeds: &spec.lookahead_seeds,
    };
    let mut cases = vec![CaseSpec {
        label: exp1.label.clone(),
        key: "x1".into(),
        inputs: base.clone(),
        reuse: &exp1.runs,
    }];
    for c in exp2.iter().chain(&exp3) {
        cases.push(CaseSpec {
            label: c.case.label.clone(),
            key: c.key.clone(),
            inputs: c.inputs.clone(),
            reuse: &c.case.runs,
        });
    }
    let contender_cases = cases
        .iter()
        .map(|c| evaluate_case(&setup, c, spec.backend, spec.sumo_bin.as_ref()))
        .collect::<Result<Vec<_>>>()?;
    stages.push(("best controller".into(), t0.elapsed().as_secs_f64()));

    // ---- experiment 4 ----
    let t0 = Instant::now();
    let scales: Vec<Inputs> = [0.85, 1.0, 1.15]
        .iter()
        .map(|&k| base.with_day(DaySpec::AverageWeekday, k))
        .collect();
    let mut rows = Vec::new();
    let (mut fixed_d, mut actuated_d) = (0.0, 0.0);
    for (variant, _) in published::EXP4_VARIANT_DELAY_S_PER_VEH {
        let p = policy(variant, &base)?;
        let (mut d, mut q, mut c) = (0.0, 0.0, 0.0);
        // (the baselines' runs are the same for every variant)
        let (mut fd, mut ad) = (0.0, 0.0);
        for inputs in &scales {
            let runs = eval((&p, variant), inputs, spec.backend)?;
            let of = |name: &str| {
                runs.iter()
                    .find(|r| r.controller == name)
                    .expect("evaluated")
            };
            let ppo = &of(variant).runs;
            d += mean_of(ppo, |m| m.delay_s_per_veh) / 3.0;
            q += mean_of(ppo, |m| m.queue_veh) / 3.0;
            c += mean_of(ppo, |m| m.co2_g_per_veh) / 3.0;
            fd += of(Row::Fixed.name()).mean_delay_s() / 3.0;
            ad += of(Row::Actuated.name()).mean_delay_s() / 3.0;
        }
        (fixed_d, actuated_d) = (fd, ad);
        rows.push(AblationRow {
            variant,
            delay_s_per_veh: d,
            queue_veh: q,
            co2_g_per_veh: c,
            spread: spread(variant, &scales)?,
        });
    }
    let exp4 = Ablation {
        rows,
        fixed_delay_s_per_veh: fixed_d,
        actuated_delay_s_per_veh: actuated_d,
    };
    stages.push(("experiment 4".into(), t0.elapsed().as_secs_f64()));

    // ---- experiment 5 ----
    let t0 = Instant::now();
    bar.set_message("experiment 5: sensing faults");
    let sensing = {
        let ppo = full.clone();
        let controllers: Vec<(String, SendFactory)> = vec![
            (
                Row::Ppo.name().to_string(),
                Box::new(move |_| {
                    Ok(Box::new(PolicyController::duration(ppo.clone(), Row::Ppo.name())) as _)
                }),
            ),
            (
                format!("actuated (T = {actuated_t} tuned)"),
                Box::new(move |_| {
                    Ok(Box::new(Actuated {
                        threshold_veh: actuated_t,
                    }) as _)
                }),
            ),
            (
                "gap-actuated".into(),
                Box::new(|_| Ok(Box::new(GapActuated::default()) as _)),
            ),
        ];
        run_sensing(&base, &controllers, seeds)?
    };
    stages.push(("experiment 5".into(), t0.elapsed().as_secs_f64()));

    // ---- training curves ----
    let mut curves = Vec::new();
    for (name, dirs) in &trained {
        if let Ok(log) = read_log(&dirs[0]) {
            curves.push(Series {
                label: name.to_string(),
                points: delay_curve(&log),
            });
        }
    }

    // ---- confirm on SUMO ----
    let mut sumo = Vec::new();
    let mut sumo_contenders = Vec::new();
    if spec.confirm_on_sumo && spec.backend == Backend::Native {
        let t0 = Instant::now();
        for scale in [1.0, 0.85, 1.15] {
            let inputs = base.with_day(DaySpec::AverageWeekday, scale);
            sumo.push(SumoCase {
                scale,
                native: eval((&full, Row::Ppo.name()), &inputs, Backend::Native)?,
                sumo: eval((&full, Row::Ppo.name()), &inputs, Backend::Sumo)?,
            });
        }
        stages.push(("confirm on SUMO".into(), t0.elapsed().as_secs_f64()));
        let t0 = Instant::now();
        for case in &sumo {
            let inputs = base.with_day(DaySpec::AverageWeekday, case.scale);
            bar.set_message(format!("the best preset on SUMO, ×{}", case.scale));
            let spec_case = CaseSpec {
                label: format!(
                    "weekday ×{} (exp. {})",
                    case.scale,
                    if case.scale == 1.0 { 1 } else { 2 }
                ),
                key: format!("x{}", case.scale),
                inputs,
                reuse: &case.sumo,
            };
            sumo_contenders.push(evaluate_case(
                &setup,
                &spec_case,
                Backend::Sumo,
                spec.sumo_bin.as_ref(),
            )?);
        }
        stages.push(("best controller on SUMO".into(), t0.elapsed().as_secs_f64()));
    }
    bar.finish_and_clear();
    Ok(Study {
        settings: s,
        base,
        trained,
        tuned_thresholds_veh: (actuated_t, pressure_t),
        exp1,
        exp2,
        exp3,
        exp4,
        curves,
        sensing,
        sumo,
        contenders: Contenders {
            policy_dir: preset_dir.clone(),
            training: preset_split,
            tuned,
            lookahead_seeds: spec.lookahead_seeds.clone(),
            cases: contender_cases,
            sumo: sumo_contenders,
        },
        stages,
    })
}

/// The threshold of `rule` with the lowest mean delay over `seeds` on the native engine.
fn tune_threshold(inputs: &Inputs, seeds: &[u64], rule: ThresholdRule) -> Result<f64> {
    let grid = [50.0, 75.0, 100.0, 150.0, 200.0, 300.0];
    Ok(best_threshold(
        &grid,
        &grid_search(rule, &grid, inputs, seeds, None)?,
    ))
}

/// The classical baselines beyond the study's two: the actuated rule and max-pressure with
/// their tuned thresholds, Webster's hourly plans designed from `inputs`' own counts, and
/// gap-based actuation with SUMO's defaults.
fn classical_baselines(
    inputs: &Inputs,
    actuated_t: f64,
    pressure_t: f64,
) -> Result<Vec<NamedController>> {
    let webster = inputs.webster()?;
    Ok(vec![
        (
            format!("actuated (T = {actuated_t} tuned)"),
            any_seed(move || {
                Box::new(Actuated {
                    threshold_veh: actuated_t,
                })
            }),
        ),
        (
            "webster".into(),
            any_seed(move || Box::new(webster.clone())),
        ),
        (
            format!("max-pressure (T = {pressure_t} tuned)"),
            any_seed(move || {
                Box::new(MaxPressure {
                    threshold_veh: pressure_t,
                })
            }),
        ),
        (
            "gap-actuated".into(),
            any_seed(|| Box::new(GapActuated::default())),
        ),
    ])
}
