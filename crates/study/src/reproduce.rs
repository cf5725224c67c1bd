//! `reproduce`: the study's four experiments on the default scenario, with a report that can be
//! held against the paper's tables and figures.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use greentime_control::mdp::{RewardForm, RewardPreset};
use greentime_control::{Actuated, GapActuated, MaxPressure};
use greentime_rl::{Policy, PpoConfig};
use greentime_scenario::{Day, DaySpec};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde_json::{Value, json};

use crate::evaluate::{
    ControllerRuns, NamedController, ThresholdRule, best_threshold, evaluate, evaluate_controllers,
    grid_search, load_policy, mean_of,
};
use crate::figures::{Band, Series, band_chart, bar_chart, line_chart};
use crate::output::write_atomic;
use crate::run::{Backend, Inputs, mean_std};
use crate::train::{TrainSpec, read_log, train};

/// What to run.
#[derive(Debug, Clone)]
pub struct ReproduceSpec {
    pub out: PathBuf,
    pub quick: bool,
    /// Trainings per policy (seeds 0..N).
    pub train_seeds: u64,
    pub eval_seeds: Vec<u64>,
    pub backend: Backend,
    pub confirm_on_sumo: bool,
    pub sumo_bin: Option<PathBuf>,
}

/// One policy to train.
#[derive(Debug, Clone)]
struct Job {
    name: &'static str,
    day: DaySpec,
    preset: RewardPreset,
    form: RewardForm,
    gamma: f64,
}

/// The policies the experiments need. PPO uses the per-second reward form, which trains the
/// better controller (`docs/ppo.md`); the study's form is trained too for experiment 1.
fn jobs() -> Vec<Job> {
    let ps = |name, day, preset| Job {
        name,
        day,
        preset,
        form: RewardForm::PerSecond,
        gamma: 0.998,
    };
    vec![
        ps("full", DaySpec::AverageWeekday, RewardPreset::Full),
        ps("weekday-mix", DaySpec::WeekdayMix, RewardPreset::Full),
        ps(
            "no-waiting",
            DaySpec::AverageWeekday,
            RewardPreset::NoWaiting,
        ),
        ps("no-queue", DaySpec::AverageWeekday, RewardPreset::NoQueue),
        ps("none", DaySpec::AverageWeekday, RewardPreset::None),
        Job {
            name: "study-form",
            day: DaySpec::AverageWeekday,
            preset: RewardPreset::Full,
            form: RewardForm::Study,
            gamma: 0.995,
        },
    ]
}

struct Settings {
    timesteps: u64,
    horizon_s: u32,
    n_steps: usize,
}

impl ReproduceSpec {
    fn settings(&self) -> Settings {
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

fn pct(x: f64, base: f64) -> String {
    format!("{:+.1}%", (x - base) / base * 100.0)
}

/// The study's published numbers (its real Kuwait data: only the relative gaps compare).
mod published {
    pub const EXP1: [(&str, f64, f64, f64); 3] = [
        ("fixed", 50.69, 261.2, 83.3),
        ("actuated", 41.52, 236.3, 75.4),
        ("ppo", 27.22, 200.4, 63.9),
    ];
    /// (scale, fixed, actuated, ppo) delay
    pub const EXP2: [(f64, f64, f64, f64); 2] =
        [(0.85, 43.34, 35.75, 26.31), (1.15, 52.11, 46.78, 29.43)];
    /// (day, fixed, actuated, ppo) delay
    pub const EXP3: [(&str, f64, f64, f64); 2] =
        [("fri", 44.47, 34.67, 25.94), ("sat", 48.56, 40.19, 26.61)];
    /// ablation delay (averaged over 0.85/1.0/1.15)
    pub const EXP4: [(&str, f64); 6] = [
        ("full", 27.81),
        ("no-waiting", 30.67),
        ("no-queue", 32.67),
        ("none", 76.61),
        ("fixed", 49.11),
        ("actuated", 41.88),
    ];
}

/// Trains (or reuses) every policy; returns their directories per job and training seed.
fn train_all(
    spec: &ReproduceSpec,
    base: &Inputs,
    stage_times: &mut Vec<(String, f64)>,
) -> Result<Vec<(Job, Vec<PathBuf>)>> {
    let t0 = Instant::now();
    let s = spec.settings();
    let mut work = Vec::new();
    for job in jobs() {
        for seed in 0..spec.train_seeds.max(1) {
            work.push((job.clone(), seed));
        }
    }
    let bar = ProgressBar::new(work.len() as u64).with_style(
        ProgressStyle::with_template(
            "reproduce: training [{bar:30}] {pos}/{len} policies · {elapsed} · ETA {eta} · {msg}",
        )
        .expect("valid template"),
    );
    // a pool of its own: the global one is sized for candle (one thread, see `main`)
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(std::thread::available_parallelism().map_or(1, usize::from))
        .build()?;
    let dirs: Vec<Result<PathBuf>> = pool.install(|| {
        work.par_iter()
            .map(|(job, seed)| {
                let dir = spec
                    .out
                    .join("policies")
                    .join(format!("{}-seed{seed}", job.name));
                let inputs = base.with_day(job.day, 1.0);
                let train_spec = TrainSpec {
                    inputs: Inputs {
                        horizon_s: s.horizon_s,
                        ..inputs
                    },
                    preset: job.preset,
                    form: job.form,
                    ppo: PpoConfig {
                        total_timesteps: s.timesteps,
                        n_steps: s.n_steps,
                        batch_size: (s.n_steps / 2).max(1),
                        gamma: job.gamma,
                        seed: *seed,
                        // as `greentime train` does by default (docs/ppo.md)
                        normalize_obs: true,
                        normalize_reward: true,
                        ..PpoConfig::default()
                    },
                    out: dir.clone(),
                    checkpoint_every: 0,
                    resume: false,
                    progress: false,
                };
                // reuse a policy trained with the same configuration on the same scenario and data
                let wanted =
                    json!({"metadata": crate::train::metadata(&train_spec), "ppo": train_spec.ppo});
                let stamp = dir.join("reproduce-job.json");
                let reuse = std::fs::read_to_string(&stamp)
                    .ok()
                    .and_then(|t| serde_json::from_str::<Value>(&t).ok())
                    == Some(wanted.clone())
                    && dir.join("manifest.json").exists();
                if !reuse {
                    train(&train_spec)
                        .with_context(|| format!("training {} seed {seed}", job.name))?;
                    write_atomic(&stamp, serde_json::to_string_pretty(&wanted)?.as_bytes())?;
                }
                bar.inc(1);
                bar.set_message(format!(
                    "{} seed {seed}{}",
                    job.name,
                    if reuse { " (reused)" } else { "" }
                ));
                Ok(dir)
            })
            .collect()
    });
    bar.finish_and_clear();
    let dirs: Vec<PathBuf> = dirs.into_iter().collect::<Result<_>>()?;
    stage_times.push(("training".into(), t0.elapsed().as_secs_f64()));
    let n = spec.train_seeds.max(1) as usize;
    Ok(jobs()
        .into_iter()
        .enumerate()
        .map(|(i, j)| (j, dirs[i * n..(i + 1) * n].to_vec()))
        .collect())
}

fn row(
    name: &str,
    runs: &ControllerRuns,
    fixed: f64,
    actuated: f64,
    published: Option<f64>,
) -> String {
    let m = |f: &dyn Fn(&greentime_simulator::Metrics) -> f64| {
        let (a, b) = mean_std(&runs.runs.iter().map(|r| f(&r.metrics)).collect::<Vec<_>>());
        format!("{a:.2} ± {b:.2}")
    };
    let delay = runs.mean_delay_s();
    format!(
        "| {name} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
        m(&|x| x.delay_s_per_veh),
        m(&|x| x.queue_veh),
        m(&|x| x.throughput_veh),
        m(&|x| x.co2_g_per_veh),
        m(&|x| x.fuel_g_per_veh),
        pct(delay, fixed),
        pct(delay, actuated),
        published.map_or_else(|| "—".to_string(), |p| format!("{p:.2}")),
    )
}

const HEADER: &str = "| controller | delay (s/veh) | queue (veh) | throughput (veh) | CO2 (g/veh) | fuel (g/veh) | delay vs fixed | delay vs actuated | study's delay |\n|---|---|---|---|---|---|---|---|---|\n";

fn hourly_bands(
    runs: &[ControllerRuns],
    f: impl Fn(&greentime_simulator::HourMetrics) -> f64,
) -> Vec<Band> {
    runs.iter()
        .map(|r| {
            let hours = r.runs.iter().map(|d| d.hourly.len()).min().unwrap_or(0);
            let points = (0..hours)
                .map(|h| {
                    let (m, s) =
                        mean_std(&r.runs.iter().map(|d| f(&d.hourly[h])).collect::<Vec<_>>());
                    (h as f64, m, s)
                })
                .collect();
            Band {
                label: r.controller.clone(),
                points,
            }
        })
        .collect()
}

/// Runs everything and writes the report; returns the report's path.
pub fn reproduce(spec: &ReproduceSpec) -> Result<PathBuf> {
    let started = Instant::now();
    let s = spec.settings();
    let out = &spec.out;
    // what can fail fast does, before hours of training: SUMO for the confirmation stage,
    // and a folder that takes files
    if spec.confirm_on_sumo && spec.backend == Backend::Native {
        greentime_sumo::find_checked_sumo(spec.sumo_bin.as_deref())
            .context("--confirm-on-sumo needs SUMO")?;
    }
    crate::output::OutputDir::prepare(
        out,
        &["report.md", "results.csv", "results.json", "manifest.json"],
    )?;
    let figures = out.join("figures");
    std::fs::create_dir_all(&figures)
        .with_context(|| format!("cannot create {}", figures.display()))?;
    let base = Inputs::default_for(DaySpec::AverageWeekday, 1.0, s.horizon_s);
    let mut stages = Vec::new();
    let trained = train_all(spec, &base, &mut stages)?;
    let policy = |name: &str, inputs: &Inputs| -> Result<Policy> {
        let dir = &trained
            .iter()
            .find(|(j, _)| j.name == name)
            .expect("known job")
            .1[0];
        Ok(load_policy(dir, inputs)?.0)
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
    let eval = |p: Option<(&Policy, &str)>, inputs: &Inputs, backend: Backend| {
        bar.set_message(format!(
            "{} on {} ×{}, seeds {:?}, {backend}",
            p.map_or("baselines", |p| p.1),
            inputs.day,
            inputs.scale,
            seeds
        ));
        let r = evaluate(p, inputs, seeds, backend, spec.sumo_bin.as_ref(), 50.0);
        bar.inc(1);
        r
    };
    // PPO's delay over the training seeds (each seed's policy evaluated on the same seeds)
    let spread = |name: &str, cases: &[Inputs]| -> Result<String> {
        let dirs = &trained
            .iter()
            .find(|(j, _)| j.name == name)
            .expect("known job")
            .1;
        if dirs.len() < 2 {
            return Ok(String::new());
        }
        let mut means = Vec::new();
        for dir in dirs {
            // the policy's delay averaged over the cases
            let mut d = 0.0;
            for inputs in cases {
                let p = load_policy(dir, inputs)?.0;
                let runs = evaluate(
                    Some((&p, name)),
                    inputs,
                    seeds,
                    spec.backend,
                    spec.sumo_bin.as_ref(),
                    50.0,
                )?;
                d += runs[0].mean_delay_s() / cases.len() as f64;
            }
            means.push(d);
        }
        let (m, sd) = mean_std(&means);
        Ok(format!(
            "Across {} training seeds, PPO's delay is {m:.2} ± {sd:.2} s/veh (the std of the per-policy means).\n\n",
            dirs.len()
        ))
    };
    let mut results = serde_json::Map::new();
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Reproduction of the study\n\ngreentime {}, {} backend, evaluation seeds {:?}, {} training seed(s), {} steps per training, {} s horizon{}.\nPPO is trained with the per-second reward form (γ 0.998 per second), which trains the better controller; the study's form (Eq. 1 once per decision) is shown in experiment 1 as `ppo (study form)`. The study's numbers come from its confidential Kuwait data and these from the synthetic default week: compare the relative gaps.\n",
        env!("CARGO_PKG_VERSION"),
        spec.backend,
        seeds,
        spec.train_seeds.max(1),
        s.timesteps,
        s.horizon_s,
        if spec.quick {
            " (--quick: a smoke run, not the study)"
        } else {
            ""
        }
    );

    // ---- experiment 1 ----
    let t0 = Instant::now();
    let full = policy("full", &base)?;
    let study_form = policy("study-form", &base)?;
    let mut exp1 = eval(Some((&full, "ppo")), &base, spec.backend)?;
    let sf = eval(Some((&study_form, "ppo (study form)")), &base, spec.backend)?;
    exp1.insert(1, sf[0].clone());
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
    let mut every_baseline: Vec<(String, Vec<ControllerRuns>)> = Vec::new();
    exp1.extend(classical(&base)?);
    every_baseline.push(("weekday ×1 (exp. 1)".into(), exp1.clone()));
    let fixed = exp1[2].mean_delay_s();
    let act = exp1[3].mean_delay_s();
    let ppo = exp1[0].mean_delay_s();
    let _ = write!(
        md,
        "## Experiment 1: average weekday (the study's Table II)\n\n{HEADER}"
    );
    for r in &exp1 {
        let p = published::EXP1
            .iter()
            .find(|x| x.0 == r.controller)
            .map(|x| x.1);
        md += &row(&r.controller, r, fixed, act, p);
    }
    let _ = writeln!(
        md,
        "\nThe study: PPO −46.3% vs fixed and −34.4% vs actuated. Here: PPO {} vs fixed and {} vs actuated; {}.\n",
        pct(ppo, fixed),
        pct(ppo, act),
        if ppo < act {
            "PPO beats both baselines, as in the study, by a smaller margin over actuated"
        } else {
            "PPO does not beat actuated here"
        }
    );
    let co2 = |i: usize| mean_of(&exp1[i].runs, |m| m.co2_g_per_veh);
    let fuel = |i: usize| mean_of(&exp1[i].runs, |m| m.fuel_g_per_veh);
    let _ = writeln!(
        md,
        "CO2 (g/veh), fixed / actuated / PPO: study 261.2 / 236.3 / 200.4 (PPO −23.3% vs fixed), here {:.1} / {:.1} / {:.1} ({}); fuel: study 83.3 / 75.4 / 63.9, here {:.1} / {:.1} / {:.1} ({}).\n",
        co2(2),
        co2(3),
        co2(0),
        pct(co2(0), co2(2)),
        fuel(2),
        fuel(3),
        fuel(0),
        pct(fuel(0), fuel(2))
    );
    md += &spread("full", std::slice::from_ref(&base))?;
    md += &margin_over_best(&exp1);
    let shown = [exp1[0].clone(), exp1[2].clone(), exp1[3].clone()];
    band_chart(
        &figures.join("exp1_hourly_delay.svg"),
        "Experiment 1: delay by hour (mean ± 1 std over seeds)",
        "delay (s/veh)",
        &hourly_bands(&shown, |h| h.delay_s_per_veh),
    )?;
    band_chart(
        &figures.join("exp1_hourly_queue.svg"),
        "Experiment 1: queue by hour",
        "queue on the controlled lanes (veh)",
        &hourly_bands(&shown, |h| h.queue_veh),
    )?;
    band_chart(
        &figures.join("exp1_hourly_green.svg"),
        "Experiment 1: mean green chosen by hour",
        "mean green (s)",
        &hourly_bands(&shown, |h| h.mean_green_s),
    )?;
    let _ = writeln!(
        md,
        "![](figures/exp1_hourly_delay.svg)\n![](figures/exp1_hourly_queue.svg)\n![](figures/exp1_hourly_green.svg)\n"
    );
    results.insert("experiment1".into(), summaries(&exp1));
    stages.push(("experiment 1".into(), t0.elapsed().as_secs_f64()));

    // ---- experiment 2 ----
    let t0 = Instant::now();
    let _ = writeln!(md, "## Experiment 2: demand ±15% (the same policy)\n");
    let mut exp2 = serde_json::Map::new();
    for (scale, pf, pa, pp) in published::EXP2 {
        let inputs = base.with_day(DaySpec::AverageWeekday, scale);
        let runs = eval(Some((&full, "ppo")), &inputs, spec.backend)?;
        let tag = format!("{}", (scale * 100.0).round() as u32);
        let case = Case {
            experiment: 2,
            title: format!("×{scale}"),
            tag,
            published: (pf, pa, pp),
        };
        let mut runs = runs;
        runs.extend(classical(&inputs)?);
        case_section(&mut md, &figures, &case, &runs)?;
        md += &spread("full", std::slice::from_ref(&inputs))?;
        md += &margin_over_best(&runs);
        every_baseline.push((format!("weekday ×{scale} (exp. 2)"), runs.clone()));
        exp2.insert(format!("x{scale}"), summaries(&runs));
    }
    results.insert("experiment2".into(), Value::Object(exp2));
    stages.push(("experiment 2".into(), t0.elapsed().as_secs_f64()));

    // ---- experiment 3 ----
    let t0 = Instant::now();
    let mix = policy("weekday-mix", &base)?;
    let _ = writeln!(
        md,
        "## Experiment 3: trained on the five weekdays, evaluated on the weekend\n"
    );
    let mut exp3 = serde_json::Map::new();
    for (day, pf, pa, pp) in published::EXP3 {
        let d = if day == "fri" { Day::Fri } else { Day::Sat };
        let inputs = base.with_day(DaySpec::One(d), 1.0);
        let runs = eval(Some((&mix, "ppo")), &inputs, spec.backend)?;
        let case = Case {
            experiment: 3,
            title: day.to_string(),
            tag: day.to_string(),
            published: (pf, pa, pp),
        };
        let mut runs = runs;
        runs.extend(classical(&inputs)?);
        case_section(&mut md, &figures, &case, &runs)?;
        md += &spread("weekday-mix", std::slice::from_ref(&inputs))?;
        md += &margin_over_best(&runs);
        every_baseline.push((format!("{day} (exp. 3)"), runs.clone()));
        exp3.insert(day.to_string(), summaries(&runs));
    }
    results.insert("experiment3".into(), Value::Object(exp3));
    stages.push(("experiment 3".into(), t0.elapsed().as_secs_f64()));
    md += &baselines_section(&every_baseline, actuated_t, pressure_t);

    // ---- experiment 4 ----
    let t0 = Instant::now();
    let _ = writeln!(
        md,
        "## Experiment 4: reward ablation (delay averaged over demand ×0.85, ×1.0, ×1.15; the study's Table III)\n\n| variant | delay (s/veh) | queue (veh) | CO2 (g/veh) | study's delay |\n|---|---|---|---|---|"
    );
    let mut bars = Vec::new();
    let mut base_means = (0.0, 0.0);
    let mut exp4 = serde_json::Map::new();
    let mut ablation_spread = Vec::new();
    for name in ["full", "no-waiting", "no-queue", "none"] {
        let p = policy(name, &base)?;
        let (mut d, mut q, mut c) = (0.0, 0.0, 0.0);
        let (mut fd, mut ad) = (0.0, 0.0);
        for scale in [0.85, 1.0, 1.15] {
            let runs = eval(
                Some((&p, name)),
                &base.with_day(DaySpec::AverageWeekday, scale),
                spec.backend,
            )?;
            d += runs[0].mean_delay_s() / 3.0;
            q += mean_of(&runs[0].runs, |m| m.queue_veh) / 3.0;
            c += mean_of(&runs[0].runs, |m| m.co2_g_per_veh) / 3.0;
            fd += runs[1].mean_delay_s() / 3.0;
            ad += runs[2].mean_delay_s() / 3.0;
        }
        base_means = (fd, ad);
        let pub_ = published::EXP4
            .iter()
            .find(|x| x.0 == name)
            .map(|x| x.1)
            .unwrap_or(f64::NAN);
        let _ = writeln!(md, "| {name} | {d:.2} | {q:.2} | {c:.1} | {pub_:.2} |");
        let scales: Vec<Inputs> = [0.85, 1.0, 1.15]
            .iter()
            .map(|&k| base.with_day(DaySpec::AverageWeekday, k))
            .collect();
        let sp = spread(name, &scales)?;
        if !sp.is_empty() {
            ablation_spread.push(format!("{name}: {}", sp.trim()));
        }
        bars.push((name.to_string(), d));
        exp4.insert(
            name.into(),
            json!({"delay_s_per_veh": d, "queue_veh": q, "co2_g_per_veh": c}),
        );
    }
    let _ = writeln!(
        md,
        "| fixed | {:.2} | | | 49.11 |\n| actuated | {:.2} | | | 41.88 |\n",
        base_means.0, base_means.1
    );
    let mut order = bars.clone();
    order.sort_by(|a, b| a.1.total_cmp(&b.1));
    let found: Vec<String> = order.iter().map(|(n, _)| n.clone()).collect();
    let _ = writeln!(
        md,
        "Ordering found (best first): {}. The study: full < no-waiting < no-queue ≪ none.\n",
        found.join(" < ")
    );
    for line in &ablation_spread {
        let _ = writeln!(md, "- {line}");
    }
    if !ablation_spread.is_empty() {
        md.push('\n');
    }
    bar_chart(
        &figures.join("exp4_ablation.svg"),
        "Experiment 4: reward ablation, delay averaged over ×0.85/×1.0/×1.15",
        "delay (s/veh)",
        &bars,
        &[
            (format!("fixed ({:.1})", base_means.0), base_means.0),
            (format!("actuated ({:.1})", base_means.1), base_means.1),
        ],
    )?;
    let _ = writeln!(md, "![](figures/exp4_ablation.svg)\n");
    results.insert("experiment4".into(), Value::Object(exp4));
    stages.push(("experiment 4".into(), t0.elapsed().as_secs_f64()));

    // ---- training curves ----
    let mut curves = Vec::new();
    for (job, dirs) in &trained {
        if let Ok(log) = read_log(&dirs[0]) {
            let points = log
                .into_iter()
                .filter_map(|(st, d)| d.map(|d| (st as f64 / 1000.0, d)))
                .collect();
            curves.push(Series {
                label: job.name.to_string(),
                points,
            });
        }
    }
    if curves.iter().any(|c| !c.points.is_empty()) {
        line_chart(
            &figures.join("training_curves.svg"),
            "Training: delay of each training episode",
            "training steps (thousands of decisions)",
            "episode delay (s/veh)",
            &curves,
            &[("actuated".into(), act), ("fixed".into(), fixed)],
        )?;
        let _ = writeln!(md, "## Training\n\n![](figures/training_curves.svg)\n");
    }

    // ---- confirm on SUMO ----
    if spec.confirm_on_sumo && spec.backend == Backend::Native {
        let t0 = Instant::now();
        let _ = writeln!(
            md,
            "## Experiments 1 and 2 on SUMO\n\nThe same policy and seeds, native engine / SUMO 1.28 over TraCI.\n\n| case | controller | delay (s/veh) | queue (veh) | throughput (veh) | CO2 (g/veh) | fuel (g/veh) |\n|---|---|---|---|---|---|---|"
        );
        for scale in [1.0, 0.85, 1.15] {
            let inputs = base.with_day(DaySpec::AverageWeekday, scale);
            let native = eval(Some((&full, "ppo")), &inputs, Backend::Native)?;
            let sumo = eval(Some((&full, "ppo")), &inputs, Backend::Sumo)?;
            for (n, s) in native.iter().zip(&sumo) {
                let both = |f: fn(&greentime_simulator::Metrics) -> f64| {
                    format!("{:.2} / {:.2}", mean_of(&n.runs, f), mean_of(&s.runs, f))
                };
                let _ = writeln!(
                    md,
                    "| weekday ×{scale} | {} | {} | {} | {} | {} | {} |",
                    n.controller,
                    both(|m| m.delay_s_per_veh),
                    both(|m| m.queue_veh),
                    both(|m| m.throughput_veh),
                    both(|m| m.co2_g_per_veh),
                    both(|m| m.fuel_g_per_veh)
                );
            }
        }
        stages.push(("confirm on SUMO".into(), t0.elapsed().as_secs_f64()));
    }

    bar.finish_and_clear();
    let total = started.elapsed().as_secs_f64();
    stages.push(("total".into(), total));
    let _ = writeln!(md, "\n## Stage times\n\n| stage | s |\n|---|---|");
    for (k, v) in &stages {
        let _ = writeln!(md, "| {k} | {v:.1} |");
    }
    let report = out.join("report.md");
    write_atomic(&report, md.as_bytes())?;
    let mut csv = String::from("path,value\n");
    flatten(&Value::Object(results.clone()), String::new(), &mut csv);
    write_atomic(&out.join("results.csv"), csv.as_bytes())?;
    write_atomic(
        &out.join("results.json"),
        serde_json::to_string_pretty(&Value::Object(results))?.as_bytes(),
    )?;
    let manifest = json!({
        "greentime_version": env!("CARGO_PKG_VERSION"),
        "scenario": base.scenario.name,
        "scenario_fingerprint": base.scenario.fingerprint(),
        "counts_fingerprint": base.counts.fingerprint,
        "backend": spec.backend,
        "eval_seeds": seeds,
        "train_seeds": spec.train_seeds.max(1),
        "timesteps": s.timesteps,
        "horizon_s": s.horizon_s,
        "quick": spec.quick,
        "policies": trained.iter().map(|(j, d)| json!({"name": j.name, "dirs": d})).collect::<Vec<_>>(),
        "stage_seconds": stages.iter().map(|(k, v)| (k.clone(), json!(v))).collect::<serde_json::Map<_, _>>(),
    });
    write_atomic(
        &out.join("manifest.json"),
        serde_json::to_string_pretty(&manifest)?.as_bytes(),
    )?;
    Ok(report)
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
            Box::new(move || {
                Box::new(Actuated {
                    threshold_veh: actuated_t,
                })
            }),
        ),
        (
            "webster".into(),
            Box::new(move || Box::new(webster.clone())),
        ),
        (
            format!("max-pressure (T = {pressure_t} tuned)"),
            Box::new(move || {
                Box::new(MaxPressure {
                    threshold_veh: pressure_t,
                })
            }),
        ),
        (
            "gap-actuated".into(),
            Box::new(|| Box::new(GapActuated::default())),
        ),
    ])
}

/// The classical controller (every row but PPO's) with the lowest mean delay.
fn best_baseline(runs: &[ControllerRuns]) -> &ControllerRuns {
    runs.iter()
        .filter(|r| !r.controller.starts_with("ppo"))
        .min_by(|a, b| a.mean_delay_s().total_cmp(&b.mean_delay_s()))
        .expect("baselines evaluated")
}

/// The baseline with the lowest mean delay among `runs` (every row but PPO's), and PPO's
/// margin over it, as a sentence.
fn margin_over_best(runs: &[ControllerRuns]) -> String {
    let ppo = runs[0].mean_delay_s();
    let best = best_baseline(runs);
    let d = best.mean_delay_s();
    format!(
        "Best classical baseline: {} at {d:.2} s/veh; PPO ({ppo:.2}) is {} against it ({}).\n\n",
        best.controller,
        pct(ppo, d),
        if ppo < d {
            "PPO wins"
        } else {
            "the classical controller wins"
        }
    )
}

/// The table of every baseline's delay on every case, with PPO's margin over the best.
fn baselines_section(
    cases: &[(String, Vec<ControllerRuns>)],
    actuated_t: f64,
    pressure_t: f64,
) -> String {
    let mut md = format!(
        "## Every baseline\n\nDelay (s/veh, mean over the evaluation seeds) of PPO and of every classical controller: the study's two (fixed 30 s, actuated T = 50), the actuated rule and max-pressure with T grid-searched on the average weekday (T = {actuated_t} and {pressure_t}), Webster's hourly plans re-timed on each case's own counts with saturation flows measured on the engine (`greentime saturation-flow`), and gap-based actuation (15 s minimum, extended while the detectors 2 s upstream see headways under 3 s, up to 60 s; SUMO's `actuated` rule).\n\n"
    );
    let Some((_, first)) = cases.first() else {
        return md;
    };
    let names: Vec<&str> = first.iter().map(|r| r.controller.as_str()).collect();
    let _ = writeln!(
        md,
        "| case | {} | best baseline | PPO vs best |\n|---|{}---|---|",
        names.join(" | "),
        "---|".repeat(names.len())
    );
    for (case, runs) in cases {
        let cells: Vec<String> = names
            .iter()
            .map(|n| {
                runs.iter()
                    .find(|r| r.controller == *n)
                    .map_or(String::new(), |r| format!("{:.2}", r.mean_delay_s()))
            })
            .collect();
        let ppo = runs[0].mean_delay_s();
        let best = best_baseline(runs);
        let _ = writeln!(
            md,
            "| {case} | {} | {} | {} |",
            cells.join(" | "),
            best.controller,
            pct(ppo, best.mean_delay_s())
        );
    }
    md.push('\n');
    md
}

/// One evaluated case of experiments 2 and 3.
struct Case {
    experiment: u32,
    title: String,
    /// File-name tag of its figures.
    tag: String,
    /// The study's delays: fixed, actuated, PPO.
    published: (f64, f64, f64),
}

/// The case's table (PPO, fixed, actuated), its comparison line and its hourly figures.
fn case_section(
    md: &mut String,
    figures: &Path,
    case: &Case,
    runs: &[ControllerRuns],
) -> Result<()> {
    let (pf, pa, pp) = case.published;
    let delay = |i: usize| runs[i].mean_delay_s();
    let (p, f, a) = (delay(0), delay(1), delay(2));
    let _ = write!(md, "### {}\n\n{HEADER}", case.title);
    let published = [Some(pp), Some(pf), Some(pa)];
    for (i, r) in runs.iter().enumerate() {
        *md += &row(&r.controller, r, f, a, published.get(i).copied().flatten());
    }
    let _ = writeln!(
        md,
        "\nPPO {} vs fixed, {} vs actuated (study: {} / {}).\n",
        pct(p, f),
        pct(p, a),
        pct(pp, pf),
        pct(pp, pa)
    );
    let (e, tag) = (case.experiment, &case.tag);
    for (what, unit, f) in [
        (
            "delay",
            "delay (s/veh)",
            (|h: &greentime_simulator::HourMetrics| h.delay_s_per_veh) as fn(&_) -> f64,
        ),
        ("queue", "queue on the controlled lanes (veh)", |h| {
            h.queue_veh
        }),
    ] {
        let file = format!("exp{e}_hourly_{what}_{tag}.svg");
        band_chart(
            &figures.join(&file),
            &format!("Experiment {e}: {what} by hour, {}", case.title),
            unit,
            // PPO and the study's two baselines, as its figures
            &hourly_bands(&runs[..3], f),
        )?;
        let _ = writeln!(md, "![](figures/{file})");
    }
    md.push('\n');
    Ok(())
}

/// One `path,value` CSV line per number of a JSON tree (e.g. `experiment1/ppo/delay_s_per_veh`).
fn flatten(v: &Value, path: String, out: &mut String) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}/{k}")
                };
                flatten(x, p, out);
            }
        }
        Value::Number(n) => {
            let _ = writeln!(out, "{path},{n}");
        }
        _ => {}
    }
}

fn summaries(runs: &[ControllerRuns]) -> Value {
    Value::Object(
        runs.iter()
            .map(|r| {
                (
                    r.controller.clone(),
                    Value::Object(crate::evaluate::summary(&r.runs)),
                )
            })
            .collect(),
    )
}
