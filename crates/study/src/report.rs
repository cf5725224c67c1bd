//! The reproduction's report: `report.md` with its figures, `results.json` and `results.csv`
//! (every number of the tables), and `manifest.json` (what ran, how long), all from a
//! [`Study`].

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Result;
use greentime_simulator::{HourMetrics, Metric, Metrics};
use serde_json::{Value, json};

use crate::evaluate::{ControllerRuns, mean_of};
use crate::experiments::{CaseRuns, PublishedCase, Row, Spread, Study};
use crate::figures::{Band, band_chart, bar_chart, line_chart};
use crate::output::write_atomic;
use crate::published::{self, ByController};
use crate::reproduce::ReproduceSpec;
use crate::run::mean_std;

/// The files `reproduce` writes at the top of its directory.
pub const FILES: [&str; 4] = ["report.md", "results.csv", "results.json", "manifest.json"];

/// The sub-directory of the figures.
pub const FIGURES: &str = "figures";

/// `x` against `base`, e.g. `-12.3%`.
fn pct(x: f64, base: f64) -> String {
    format!("{:+.1}%", (x - base) / base * 100.0)
}

/// [`pct`] with a typographic minus (the sentences quoting the study).
fn pct_typeset(x: f64, base: f64) -> String {
    pct(x, base).replace('-', "−")
}

const HEADER: &str = "| controller | delay (s/veh) | queue (veh) | throughput (veh) | CO2 (g/veh) | fuel (g/veh) | delay vs fixed | delay vs actuated | study's delay |\n|---|---|---|---|---|---|---|---|---|\n";

/// One controller's row of a case table: each metric's mean ± std over the seeds, the delay
/// against fixed and actuated, and the study's delay.
fn row(runs: &ControllerRuns, case: &CaseRuns, published: Option<&ByController>) -> String {
    let m = |f: &dyn Fn(&Metrics) -> f64| {
        let (a, b) = mean_std(&runs.runs.iter().map(|r| f(&r.metrics)).collect::<Vec<_>>());
        format!("{a:.2} ± {b:.2}")
    };
    let delay = runs.mean_delay_s();
    let study = published
        .zip(Row::named(&runs.controller))
        .and_then(|(p, r)| p.of(r));
    format!(
        "| {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
        runs.controller,
        m(&|x| x.delay_s_per_veh),
        m(&|x| x.queue_veh),
        m(&|x| x.throughput_veh),
        m(&|x| x.co2_g_per_veh),
        m(&|x| x.fuel_g_per_veh),
        pct(delay, case.delay_s(Row::Fixed)),
        pct(delay, case.delay_s(Row::Actuated)),
        study.map_or_else(|| "—".to_string(), |p| format!("{p:.2}")),
    )
}

/// A case's table: the header and every controller's row.
fn table(case: &CaseRuns, published: &ByController) -> String {
    let mut md = HEADER.to_string();
    for r in &case.runs {
        md += &row(r, case, Some(published));
    }
    md
}

/// The hourly series of PPO and the study's two baselines (as its figures show), mean ± std
/// over the seeds.
fn hourly_bands(case: &CaseRuns, f: impl Fn(&HourMetrics) -> f64) -> Vec<Band> {
    Row::STUDY
        .iter()
        .map(|&row| {
            let r = case.get(row);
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

/// The spread over training seeds as a sentence (nothing with one training seed).
fn spread_sentence(spread: Option<&Spread>) -> String {
    spread.map_or_else(String::new, |s| {
        format!(
            "Across {} training seeds, PPO's delay is {:.2} ± {:.2} s/veh (the std of the per-policy means).\n\n",
            s.policies, s.mean_delay_s_per_veh, s.std_delay_s_per_veh
        )
    })
}

/// The best classical baseline of a case and PPO's margin over it, as a sentence.
fn margin_over_best(case: &CaseRuns) -> String {
    let ppo = case.delay_s(Row::Ppo);
    let best = case.best_baseline();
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

/// Writes the report, its figures, the results and the manifest; returns the report's path.
pub fn write(spec: &ReproduceSpec, study: &Study) -> Result<PathBuf> {
    let out = &spec.out;
    let figures = out.join(FIGURES);
    let s = &study.settings;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Reproduction of the study\n\ngreentime {}, {} backend, evaluation seeds {:?}, {} training seed(s), {} steps per training, {} s horizon{}.\nPPO is trained with the per-second reward form (γ 0.998 per second), which trains the better controller; the study's form (Eq. 1 once per decision) is shown in experiment 1 as `ppo (study form)`. The study's numbers come from its confidential Kuwait data and these from the synthetic default week: compare the relative gaps.\n",
        env!("CARGO_PKG_VERSION"),
        spec.backend,
        spec.eval_seeds,
        spec.train_seeds.max(1),
        s.timesteps,
        s.horizon_s,
        if spec.quick {
            " (--quick: a smoke run, not the study)"
        } else {
            ""
        }
    );
    md += &experiment1(&figures, &study.exp1)?;
    let _ = writeln!(md, "## Experiment 2: demand ±15% (the same policy)\n");
    for case in &study.exp2 {
        md += &case_section(&figures, case)?;
    }
    let _ = writeln!(
        md,
        "## Experiment 3: trained on the five weekdays, evaluated on the weekend\n"
    );
    for case in &study.exp3 {
        md += &case_section(&figures, case)?;
    }
    md += &baselines_section(study);
    md += &crate::contenders_report::section(&study.contenders, &spec.eval_seeds);
    md += &experiment4(&figures, study)?;
    md += &experiment5(&figures, study)?;
    md += &training(&figures, study)?;
    md += &sumo_section(study);
    let _ = writeln!(md, "\n## Stage times\n\n| stage | s |\n|---|---|");
    for (k, v) in &study.stages {
        let _ = writeln!(md, "| {k} | {v:.1} |");
    }
    let report = out.join("report.md");
    write_atomic(&report, md.as_bytes())?;
    let results = results(study);
    let mut csv = String::from("path,value\n");
    flatten(&results, String::new(), &mut csv);
    write_atomic(&out.join("results.csv"), csv.as_bytes())?;
    write_atomic(
        &out.join("results.json"),
        serde_json::to_string_pretty(&results)?.as_bytes(),
    )?;
    write_atomic(
        &out.join("manifest.json"),
        serde_json::to_string_pretty(&manifest(spec, study))?.as_bytes(),
    )?;
    Ok(report)
}

/// Experiment 1's section: the table, the comparisons with the study, the hourly figures.
fn experiment1(figures: &Path, exp1: &CaseRuns) -> Result<String> {
    let p = &published::EXP1;
    let mut md = format!(
        "## Experiment 1: average weekday (the study's Table II)\n\n{}",
        table(exp1, &p.delay_s_per_veh)
    );
    let (ppo, fixed, act) = (
        exp1.delay_s(Row::Ppo),
        exp1.delay_s(Row::Fixed),
        exp1.delay_s(Row::Actuated),
    );
    let pd = &p.delay_s_per_veh;
    let _ = writeln!(
        md,
        "\nThe study: PPO {} vs fixed and {} vs actuated. Here: PPO {} vs fixed and {} vs actuated; {}.\n",
        pct_typeset(pd.ppo, pd.fixed),
        pct_typeset(pd.ppo, pd.actuated),
        pct(ppo, fixed),
        pct(ppo, act),
        if ppo < act {
            "PPO beats both baselines, as in the study, by a smaller margin over actuated"
        } else {
            "PPO does not beat actuated here"
        }
    );
    let co2 = |r: Row| mean_of(&exp1.get(r).runs, |m| m.co2_g_per_veh);
    let fuel = |r: Row| mean_of(&exp1.get(r).runs, |m| m.fuel_g_per_veh);
    let (pc, pf) = (&p.co2_g_per_veh, &p.fuel_g_per_veh);
    let _ = writeln!(
        md,
        "CO2 (g/veh), fixed / actuated / PPO: study {:.1} / {:.1} / {:.1} (PPO {} vs fixed), here {:.1} / {:.1} / {:.1} ({}); fuel: study {:.1} / {:.1} / {:.1}, here {:.1} / {:.1} / {:.1} ({}).\n",
        pc.fixed,
        pc.actuated,
        pc.ppo,
        pct_typeset(pc.ppo, pc.fixed),
        co2(Row::Fixed),
        co2(Row::Actuated),
        co2(Row::Ppo),
        pct(co2(Row::Ppo), co2(Row::Fixed)),
        pf.fixed,
        pf.actuated,
        pf.ppo,
        fuel(Row::Fixed),
        fuel(Row::Actuated),
        fuel(Row::Ppo),
        pct(fuel(Row::Ppo), fuel(Row::Fixed))
    );
    md += &spread_sentence(exp1.spread.as_ref());
    md += &margin_over_best(exp1);
    for (file, title, unit, f) in [
        (
            "exp1_hourly_delay.svg",
            "Experiment 1: delay by hour (mean ± 1 std over seeds)",
            "delay (s/veh)",
            (|h: &HourMetrics| h.delay_s_per_veh) as fn(&_) -> f64,
        ),
        (
            "exp1_hourly_queue.svg",
            "Experiment 1: queue by hour",
            "queue on the controlled lanes (veh)",
            |h| h.queue_veh,
        ),
        (
            "exp1_hourly_green.svg",
            "Experiment 1: mean green chosen by hour",
            "mean green (s)",
            |h| h.mean_green_s,
        ),
    ] {
        band_chart(&figures.join(file), title, unit, &hourly_bands(exp1, f))?;
    }
    let _ = writeln!(
        md,
        "![](figures/exp1_hourly_delay.svg)\n![](figures/exp1_hourly_queue.svg)\n![](figures/exp1_hourly_green.svg)\n"
    );
    Ok(md)
}

/// A case of experiments 2 and 3: its table, the comparison with the study, its hourly
/// figures, the spread over training seeds and PPO's margin over the best baseline.
fn case_section(figures: &Path, pc: &PublishedCase) -> Result<String> {
    let case = &pc.case;
    let p = &pc.published;
    let mut md = format!("### {}\n\n{}", pc.title, table(case, p));
    let (ppo, f, a) = (
        case.delay_s(Row::Ppo),
        case.delay_s(Row::Fixed),
        case.delay_s(Row::Actuated),
    );
    let _ = writeln!(
        md,
        "\nPPO {} vs fixed, {} vs actuated (study: {} / {}).\n",
        pct(ppo, f),
        pct(ppo, a),
        pct(p.ppo, p.fixed),
        pct(p.ppo, p.actuated)
    );
    let (e, tag) = (pc.experiment, &pc.tag);
    for (what, unit, f) in [
        (
            "delay",
            "delay (s/veh)",
            (|h: &HourMetrics| h.delay_s_per_veh) as fn(&_) -> f64,
        ),
        ("queue", "queue on the controlled lanes (veh)", |h| {
            h.queue_veh
        }),
    ] {
        let file = format!("exp{e}_hourly_{what}_{tag}.svg");
        band_chart(
            &figures.join(&file),
            &format!("Experiment {e}: {what} by hour, {}", pc.title),
            unit,
            &hourly_bands(case, f),
        )?;
        let _ = writeln!(md, "![](figures/{file})");
    }
    md.push('\n');
    md += &spread_sentence(case.spread.as_ref());
    md += &margin_over_best(case);
    Ok(md)
}

/// Every case of experiments 1-3, in order.
fn cases(study: &Study) -> impl Iterator<Item = &CaseRuns> {
    std::iter::once(&study.exp1).chain(study.exp2.iter().chain(&study.exp3).map(|c| &c.case))
}

/// The table of every baseline's delay on every case, with PPO's margin over the best.
fn baselines_section(study: &Study) -> String {
    let (actuated_t, pressure_t) = study.tuned_thresholds_veh;
    let mut md = format!(
        "## Every baseline\n\nDelay (s/veh, mean over the evaluation seeds) of PPO and of every classical controller: the study's two (fixed 30 s, actuated T = 50), the actuated rule and max-pressure with T grid-searched on the average weekday (T = {actuated_t} and {pressure_t}), Webster's hourly plans re-timed on each case's own counts with saturation flows measured on the engine (`greentime saturation-flow`), and gap-based actuation (15 s minimum, extended while the detectors 2 s upstream see headways under 3 s, up to 60 s; SUMO's `actuated` rule).\n\n"
    );
    let names: Vec<&str> = study
        .exp1
        .runs
        .iter()
        .map(|r| r.controller.as_str())
        .collect();
    let _ = writeln!(
        md,
        "| case | {} | best baseline | PPO vs best |\n|---|{}---|---|",
        names.join(" | "),
        "---|".repeat(names.len())
    );
    for case in cases(study) {
        let cells: Vec<String> = names
            .iter()
            .map(|n| {
                case.runs
                    .iter()
                    .find(|r| r.controller == *n)
                    .map_or(String::new(), |r| format!("{:.2}", r.mean_delay_s()))
            })
            .collect();
        let best = case.best_baseline();
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} |",
            case.label,
            cells.join(" | "),
            best.controller,
            pct(case.delay_s(Row::Ppo), best.mean_delay_s())
        );
    }
    md.push('\n');
    md
}

/// Experiment 4's section: the ablation table, the orderings found and published, the figure.
fn experiment4(figures: &Path, study: &Study) -> Result<String> {
    let a = &study.exp4;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "## Experiment 4: reward ablation (delay averaged over demand ×0.85, ×1.0, ×1.15; the study's Table III)\n\n| variant | delay (s/veh) | queue (veh) | CO2 (g/veh) | study's delay |\n|---|---|---|---|---|"
    );
    for r in &a.rows {
        let study_d = published::exp4_variant_delay_s(r.variant).unwrap_or(f64::NAN);
        let _ = writeln!(
            md,
            "| {} | {:.2} | {:.2} | {:.1} | {study_d:.2} |",
            r.variant, r.delay_s_per_veh, r.queue_veh, r.co2_g_per_veh
        );
    }
    let _ = writeln!(
        md,
        "| fixed | {:.2} | | | {:.2} |\n| actuated | {:.2} | | | {:.2} |\n",
        a.fixed_delay_s_per_veh,
        published::EXP4_FIXED_DELAY_S_PER_VEH,
        a.actuated_delay_s_per_veh,
        published::EXP4_ACTUATED_DELAY_S_PER_VEH
    );
    let mut order: Vec<_> = a.rows.iter().collect();
    order.sort_by(|x, y| x.delay_s_per_veh.total_cmp(&y.delay_s_per_veh));
    let found: Vec<&str> = order.iter().map(|r| r.variant).collect();
    let _ = writeln!(
        md,
        "Ordering found (best first): {}. The study: {}.\n",
        found.join(" < "),
        published::exp4_ordering()
    );
    let spreads: Vec<String> = a
        .rows
        .iter()
        .filter(|r| r.spread.is_some())
        .map(|r| {
            format!(
                "{}: {}",
                r.variant,
                spread_sentence(r.spread.as_ref()).trim()
            )
        })
        .collect();
    for line in &spreads {
        let _ = writeln!(md, "- {line}");
    }
    if !spreads.is_empty() {
        md.push('\n');
    }
    let bars: Vec<(String, f64)> = a
        .rows
        .iter()
        .map(|r| (r.variant.to_string(), r.delay_s_per_veh))
        .collect();
    let (fd, ad) = (a.fixed_delay_s_per_veh, a.actuated_delay_s_per_veh);
    bar_chart(
        &figures.join("exp4_ablation.svg"),
        "Experiment 4: reward ablation, delay averaged over ×0.85/×1.0/×1.15",
        "delay (s/veh)",
        &bars,
        &[
            (format!("fixed ({fd:.1})"), fd),
            (format!("actuated ({ad:.1})"), ad),
        ],
    )?;
    let _ = writeln!(md, "![](figures/exp4_ablation.svg)\n");
    Ok(md)
}

/// The training curves' figure and section (none when no log holds an episode).
fn training(figures: &Path, study: &Study) -> Result<String> {
    if !study.curves.iter().any(|c| !c.points.is_empty()) {
        return Ok(String::new());
    }
    line_chart(
        &figures.join("training_curves.svg"),
        "Training: delay of each training episode",
        "training steps (thousands of decisions)",
        "episode delay (s/veh)",
        &study.curves,
        &[
            ("actuated".into(), study.exp1.delay_s(Row::Actuated)),
            ("fixed".into(), study.exp1.delay_s(Row::Fixed)),
        ],
    )?;
    Ok("## Training\n\n![](figures/training_curves.svg)\n\n".into())
}

/// Experiments 1 and 2 on both backends, side by side (none without the SUMO runs).
fn sumo_section(study: &Study) -> String {
    if study.sumo.is_empty() {
        return String::new();
    }
    let mut md = String::from(
        "## Experiments 1 and 2 on SUMO\n\nThe same policy and seeds, native engine / SUMO 1.28 over TraCI.\n\n| case | controller | delay (s/veh) | queue (veh) | throughput (veh) | CO2 (g/veh) | fuel (g/veh) |\n|---|---|---|---|---|---|---|\n",
    );
    for case in &study.sumo {
        for n in &case.native {
            let s = case
                .sumo
                .iter()
                .find(|s| s.controller == n.controller)
                .expect("the same controllers on both backends");
            let both = |f: fn(&Metrics) -> f64| {
                format!("{:.2} / {:.2}", mean_of(&n.runs, f), mean_of(&s.runs, f))
            };
            let _ = writeln!(
                md,
                "| weekday ×{} | {} | {} | {} | {} | {} | {} |",
                case.scale,
                n.controller,
                both(|m| m.delay_s_per_veh),
                both(|m| m.queue_veh),
                both(|m| m.throughput_veh),
                both(|m| m.co2_g_per_veh),
                both(|m| m.fuel_g_per_veh)
            );
        }
    }
    md
}

/// Each controller's [`crate::evaluate::summary`] by name.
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

/// Experiment 5's section: delay, penalty and fallback share under each sensing fault.
fn experiment5(figures: &Path, study: &Study) -> Result<String> {
    let e = &study.sensing;
    if e.rows.is_empty() {
        return Ok(String::new());
    }
    let mut md = String::from(
        "## Experiment 5: sensing faults (behind `serve`'s safety envelope)\n\nEach controller runs on the field rig behind the envelope of `greentime serve` (`docs/serve.md`) on the average weekday: detector noise (counts and waiting times scaled by a factor uniform in ±x), a share of the controlled lanes' detectors silent all day (drawn per seed), every reading late (the envelope's maximum age raised by the latency), or readings lost. Delay in s/veh (mean over the evaluation seeds), its change from the controller's fault-free run, and the share of green time the fallback (gap-actuated on the live detectors, or the program) decided.\n\n| fault |",
    );
    for c in &e.controllers {
        let _ = write!(md, " {c} |");
    }
    md += "\n|---|";
    md += &"---|".repeat(e.controllers.len());
    md.push('\n');
    for f in &e.faults {
        let _ = write!(md, "| {f} |");
        for c in &e.controllers {
            let r = e
                .rows
                .iter()
                .find(|r| &r.fault == f && &r.controller == c)
                .expect("every cell");
            let _ = write!(
                md,
                " {:.2} ({:+.2}) · {:.0}% |",
                r.delay_s_per_veh,
                r.penalty_s_per_veh,
                100.0 * r.fallback_share
            );
        }
        md.push('\n');
    }
    let out_of_bounds: u64 = e.rows.iter().map(|r| r.greens_out_of_bounds).sum();
    let _ = writeln!(
        md,
        "\nA silent detector sends every controller to the fallback for the whole day (the envelope runs the primary controller only on complete readings), so the rows of failed lanes are gap-actuated control on the live detectors, the same for every column. Greens outside their phase's bounds over every run: {out_of_bounds}.\n"
    );
    let series: Vec<(String, Vec<f64>)> = e
        .controllers
        .iter()
        .map(|c| {
            let v = e
                .faults
                .iter()
                .map(|f| {
                    e.rows
                        .iter()
                        .find(|r| &r.fault == f && &r.controller == c)
                        .map_or(f64::NAN, |r| r.delay_s_per_veh)
                })
                .collect();
            (c.clone(), v)
        })
        .collect();
    crate::figures::grouped_bar_chart(
        &figures.join("exp5_sensing.svg"),
        "Experiment 5: delay under sensing faults",
        "delay (s/veh)",
        &e.faults,
        &series,
    )?;
    let _ = writeln!(md, "![](figures/exp5_sensing.svg)\n");
    Ok(md)
}

/// Every number of the tables as one JSON tree (`results.json`).
fn results(study: &Study) -> Value {
    let by_key = |cases: &[PublishedCase]| {
        Value::Object(
            cases
                .iter()
                .map(|c| (c.key.clone(), summaries(&c.case.runs)))
                .collect(),
        )
    };
    let exp4 = study
        .exp4
        .rows
        .iter()
        .map(|r| {
            (
                r.variant.to_string(),
                json!({
                    Metric::DelaySPerVeh.name(): r.delay_s_per_veh,
                    Metric::QueueVeh.name(): r.queue_veh,
                    Metric::Co2GPerVeh.name(): r.co2_g_per_veh,
                }),
            )
        })
        .collect::<serde_json::Map<_, _>>();
    json!({
        "experiment1": summaries(&study.exp1.runs),
        "experiment2": by_key(&study.exp2),
        "experiment3": by_key(&study.exp3),
        "experiment4": exp4,
        "experiment5": sensing_results(&study.sensing),
        "best_controller": crate::contenders_report::results(&study.contenders),
    })
}

/// Experiment 5's numbers by fault, then controller.
fn sensing_results(e: &crate::sensing::Sensing) -> Value {
    let mut by_fault = serde_json::Map::new();
    for r in &e.rows {
        let cell = json!({
            Metric::DelaySPerVeh.name(): r.delay_s_per_veh,
            "delay_std_s_per_veh": r.delay_std_s_per_veh,
            "penalty_s_per_veh": r.penalty_s_per_veh,
            "fallback_share": r.fallback_share,
        });
        by_fault
            .entry(r.fault.clone())
            .or_insert_with(|| json!({}))
            .as_object_mut()
            .expect("an object")
            .insert(r.controller.clone(), cell);
    }
    Value::Object(by_fault)
}

/// What ran: versions, fingerprints, seeds, settings, the policies and the stage times.
fn manifest(spec: &ReproduceSpec, study: &Study) -> Value {
    let base = &study.base;
    json!({
        "greentime_version": env!("CARGO_PKG_VERSION"),
        "scenario": base.scenario.name,
        "scenario_fingerprint": base.scenario.fingerprint(),
        "counts_fingerprint": base.counts.fingerprint,
        "backend": spec.backend,
        "eval_seeds": spec.eval_seeds,
        "train_seeds": spec.train_seeds.max(1),
        "timesteps": study.settings.timesteps,
        "horizon_s": study.settings.horizon_s,
        "quick": spec.quick,
        // relative to the output folder, so that the manifest stays true wherever it is moved
        "policies": study.trained.iter().map(|(n, dirs)| {
            let dirs: Vec<_> = dirs.iter().map(|d| d.strip_prefix(&spec.out).unwrap_or(d)).collect();
            json!({"name": n, "dirs": dirs})
        }).collect::<Vec<_>>(),
        "best_policy": study.contenders.policy_dir.strip_prefix(&spec.out).unwrap_or(&study.contenders.policy_dir),
        "lookahead_seeds": spec.lookahead_seeds,
        "stage_seconds": study.stages.iter().map(|(k, v)| (k.clone(), json!(v))).collect::<serde_json::Map<_, _>>(),
    })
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
