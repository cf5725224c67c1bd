//! The report's section on the best learned controller against every other
//! ([`crate::contenders`]), and its numbers in `results.json`.

use std::fmt::Write as _;

use serde_json::{Value, json};

use crate::contenders::{
    ContenderCase, Contenders, FLOOR, LEARNED, SAMPLED_FUTURES, SAMPLED_WINDOW_S,
};

/// A margin as a fraction, e.g. `-2.8%`.
fn pct(fraction: f64) -> String {
    format!("{:+.1}%", fraction * 100.0)
}

/// The Markdown section (nothing when no case was run).
pub fn section(c: &Contenders, eval_seeds: &[u64]) -> String {
    if c.cases.is_empty() {
        return String::new();
    }
    let t = c.tuned;
    let training = c.training.map_or_else(
        || "its policy reused from an earlier run of `reproduce`".to_string(),
        |s| {
            format!(
                "trained in {:.0} s: teacher {:.0} s, fitting {:.0} s, PPO {:.0} s, selection {:.0} s",
                s.total_s, s.teacher_s, s.fitting_s, s.ppo_s, s.selection_s
            )
        },
    );
    let mut md = format!(
        "## The best controller\n\n`greentime train --preset best` (`docs/lookahead.md`), trained once on the average weekday ×1 with training seed 0 ({training}), is evaluated on every case beside the study's PPO (both reward forms), every classical controller — the actuated rule and max-pressure with T and gap-actuation with its max gap tuned on the average weekday as `evaluate --baselines all` tunes them (T = {} and {}, max gap {} s), Webster's plans, the study's two and gap-actuation with SUMO's 3-s default — the deployable lookahead (`{}`: sampled futures, second by second, {SAMPLED_FUTURES} futures, a {SAMPLED_WINDOW_S}-s window: the preset's teacher) and the floor (`{FLOOR}`: the true future, each green's length searched every 5 s then every second near the best, two cycles ahead); both lookaheads' later greens are the tuned gap-actuation's. Delay in s/veh, mean over the evaluation seeds {eval_seeds:?}; the two lookaheads over seeds {:?} only (tens of seconds per day each). In brackets: the delay against the best classical controller of the case on the same seeds.\n\n",
        t.actuated_t_veh,
        t.pressure_t_veh,
        t.max_gap_s,
        crate::contenders::SAMPLED,
        c.lookahead_seeds,
    );
    md += &tables(&c.cases);
    if !c.sumo.is_empty() {
        let _ = writeln!(
            md,
            "### On SUMO (experiments 1 and 2)\n\nThe same policies, controllers and seeds on SUMO over TraCI (the lookaheads' twin is the native engine, with the run's arrivals).\n"
        );
        md += &tables(&c.sumo);
    }
    md
}

/// The every-controller table and the margins table of `cases`.
fn tables(cases: &[ContenderCase]) -> String {
    let mut md = String::new();
    let labels: Vec<&str> = cases.iter().map(|c| c.label.as_str()).collect();
    let _ = writeln!(
        md,
        "| controller | {} |\n|---|{}",
        labels.join(" | "),
        "---|".repeat(labels.len())
    );
    for row in &cases[0].contenders {
        let cells: Vec<String> = cases
            .iter()
            .map(|case| {
                case.get(row.name()).map_or(String::new(), |c| {
                    format!("{:.2} ({})", c.mean_delay_s(), pct(case.margin(c)))
                })
            })
            .collect();
        let _ = writeln!(md, "| {} | {} |", row.name(), cells.join(" | "));
    }
    let _ = writeln!(
        md,
        "\n| case | best classical controller | its delay (s/veh) | {LEARNED} | vs best classical | floor | vs best classical (same seeds) |\n|---|---|---|---|---|---|---|"
    );
    for case in cases {
        let best = case.best_classical();
        let of = |name: &str| {
            case.get(name)
                .map_or(("—".to_string(), "—".to_string()), |c| {
                    (format!("{:.2}", c.mean_delay_s()), pct(case.margin(c)))
                })
        };
        let (learned, learned_m) = of(LEARNED);
        let (floor, floor_m) = of(FLOOR);
        let _ = writeln!(
            md,
            "| {} | {} | {:.2} | {learned} | {learned_m} | {floor} | {floor_m} |",
            case.label,
            best.name(),
            best.mean_delay_s()
        );
    }
    md.push('\n');
    md
}

/// The section's numbers: per case and controller the `simulate` keys with their `_std`, the
/// seeds and the margin against the best classical controller.
pub fn results(c: &Contenders) -> Value {
    let by_case = |cases: &[ContenderCase]| -> Value {
        Value::Object(
            cases
                .iter()
                .map(|case| {
                    let rows = case
                        .contenders
                        .iter()
                        .map(|x| {
                            let mut v = crate::evaluate::summary(&x.runs.runs);
                            v.insert("seeds".into(), json!(x.seeds));
                            v.insert("delay_vs_best_classical".into(), json!(case.margin(x)));
                            (x.name().to_string(), Value::Object(v))
                        })
                        .collect();
                    (case.key.clone(), Value::Object(rows))
                })
                .collect(),
        )
    };
    let mut out = json!({
        "tuned": c.tuned,
        "lookahead_seeds": c.lookahead_seeds,
        "cases": by_case(&c.cases),
    });
    if let Some(s) = c.training {
        out["training_seconds"] = json!(s);
    }
    if !c.sumo.is_empty() {
        out["sumo"] = by_case(&c.sumo);
    }
    out
}
