//! `reproduce --quick` runs the whole pipeline; every table and figure exists, parses and holds
//! finite numbers.

use greentime_study::Backend;
use greentime_study::reproduce::{ReproduceSpec, reproduce};

#[test]
fn quick_reproduction_writes_every_table_and_figure() {
    let dir = tempfile::tempdir().unwrap();
    let spec = ReproduceSpec {
        out: dir.path().to_path_buf(),
        quick: true,
        train_seeds: 1,
        eval_seeds: vec![0, 1],
        backend: Backend::Native,
        confirm_on_sumo: false,
        sumo_bin: None,
        lookahead_seeds: vec![1],
    };
    let report = reproduce(&spec).unwrap();
    let md = std::fs::read_to_string(&report).unwrap();
    for section in [
        "## Experiment 1",
        "## Experiment 2",
        "### ×0.85",
        "### ×1.15",
        "## Experiment 3",
        "### fri",
        "### sat",
        "## Experiment 4",
        "Ordering found",
        "## Stage times",
    ] {
        assert!(md.contains(section), "report lacks {section}");
    }
    // every table row holds numbers, and no NaN made it into the report
    assert!(!md.contains("NaN") && !md.contains("inf"), "{md}");
    // the experiments' sections (the best-controller section has rows of its own, checked below)
    let (experiments, best_section) = md
        .split_once("## The best controller")
        .expect("the best-controller section");
    let rows = experiments
        .lines()
        .filter(|l| l.starts_with("| ppo |"))
        .count();
    assert_eq!(rows, 5, "PPO rows in experiments 1, 2 (two) and 3 (two)");
    // every classical baseline in every case, with PPO's margin over the best of them
    for baseline in [
        "| webster |",
        "| gap-actuated |",
        "| max-pressure (T = ",
        "| actuated (T = ",
    ] {
        let n = experiments
            .lines()
            .filter(|l| l.starts_with(baseline))
            .count();
        assert_eq!(n, 5, "{baseline} rows in experiments 1, 2 and 3");
    }
    assert_eq!(md.matches("Best classical baseline: ").count(), 5);
    let every = experiments
        .split("## Every baseline")
        .nth(1)
        .expect("the every-baseline section");
    let split = |l: &str| -> Vec<String> {
        l.trim_matches('|')
            .split('|')
            .map(|c| c.trim().to_string())
            .collect()
    };
    let header = split(
        every
            .lines()
            .find(|l| l.starts_with("| case |"))
            .expect("the table header"),
    );
    let case_rows: Vec<&str> = every
        .lines()
        .filter(|l| l.starts_with("| weekday") || l.starts_with("| fri") || l.starts_with("| sat"))
        .collect();
    assert_eq!(case_rows.len(), 5, "{every}");
    for row in case_rows {
        let cells = split(row);
        assert_eq!(cells.len(), header.len(), "{row}");
        let value = |name: &str| -> Option<f64> {
            let at = header.iter().position(|h| h == name)?;
            cells[at].parse().ok()
        };
        // the named best is the lowest delay among the baselines, and the margin is PPO's
        // delay against it
        let baselines: Vec<f64> = header[1..header.len() - 2]
            .iter()
            .filter(|h| !h.starts_with("ppo"))
            .filter_map(|h| value(h))
            .collect();
        assert_eq!(baselines.len(), 6, "{row}");
        let best = value(&cells[header.len() - 2]).unwrap();
        assert!(baselines.iter().all(|&b| b >= best), "{row}");
        let ppo = value("ppo").unwrap();
        let margin: f64 = cells[header.len() - 1]
            .trim_end_matches('%')
            .parse()
            .unwrap();
        assert!((margin - (ppo - best) / best * 100.0).abs() < 0.1, "{row}");
    }
    best_controller_section(best_section.split("\n## ").next().unwrap(), &split);
    // tables are contiguous (a blank line would end a Markdown table)
    assert!(!md.contains("|---|---|---|---|---|---|---|---|---|\n\n"));
    for f in [
        "exp1_hourly_delay.svg",
        "exp1_hourly_queue.svg",
        "exp1_hourly_green.svg",
        "exp2_hourly_delay_85.svg",
        "exp2_hourly_queue_115.svg",
        "exp3_hourly_delay_fri.svg",
        "exp3_hourly_queue_sat.svg",
        "exp4_ablation.svg",
        "exp5_sensing.svg",
        "training_curves.svg",
    ] {
        let svg = std::fs::read_to_string(dir.path().join("figures").join(f)).unwrap();
        let doc = roxmltree::Document::parse(&svg).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert_eq!(doc.root_element().tag_name().name(), "svg", "{f}");
        assert!(svg.contains("<text"), "{f}: axes and legend are text");
        assert!(!svg.contains("NaN"), "{f}");
    }
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("results.json")).unwrap())
            .unwrap();
    let e1 = &results["experiment1"];
    for c in ["ppo", "fixed", "actuated"] {
        let d = e1[c]["delay_s_per_veh"].as_f64().unwrap();
        assert!(d.is_finite() && d > 0.0, "{c}: {d}");
    }
    // experiment 5: every fault, every controller; no fallback without a fault, some with
    // failed detectors
    let e5 = results["experiment5"].as_object().unwrap();
    assert_eq!(e5.len(), 8);
    for (fault, by) in e5 {
        for c in ["ppo", "gap-actuated"] {
            let d = by[c]["delay_s_per_veh"].as_f64().unwrap();
            assert!(d.is_finite() && d > 0.0, "{fault} {c}: {d}");
            let share = by[c]["fallback_share"].as_f64().unwrap();
            assert!((0.0..=1.0).contains(&share), "{fault} {c}: {share}");
        }
    }
    assert_eq!(e5["none"]["ppo"]["fallback_share"], 0.0);
    assert!(
        e5["30% of lanes failed"]["ppo"]["fallback_share"]
            .as_f64()
            .unwrap()
            > 0.0
    );
    // the best controller's numbers: every case, the lookaheads on their own seeds
    let best = &results["best_controller"];
    let cases = best["cases"].as_object().unwrap();
    assert_eq!(cases.len(), 5);
    for (case, rows) in cases {
        assert_eq!(
            rows["floor (lookahead-clairvoyant)"]["seeds"],
            serde_json::json!([1]),
            "{case}"
        );
        assert_eq!(
            rows["learned (preset best)"]["seeds"],
            serde_json::json!([0, 1]),
            "{case}"
        );
    }
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("manifest.json")).unwrap())
            .unwrap();
    assert!(manifest["stage_seconds"]["total"].as_f64().unwrap() > 0.0);
    assert_eq!(manifest["policies"].as_array().unwrap().len(), 6);
    // a second run reuses the trained policies
    let again = std::fs::read_to_string(reproduce(&spec).unwrap()).unwrap();
    assert_eq!(
        again
            .split("## The best controller")
            .next()
            .unwrap()
            .lines()
            .filter(|l| l.starts_with("| ppo |"))
            .count(),
        5
    );
    // the preset too, and the second report says so; its rows are the first run's
    assert!(
        again.contains("its policy reused from an earlier run"),
        "{again}"
    );
    let learned_row = |md: &str| {
        md.lines()
            .find(|l| l.starts_with("| learned (preset best) |"))
            .unwrap()
            .to_string()
    };
    assert_eq!(learned_row(&again), learned_row(&md));
}

/// The best-controller section: a row per controller with a cell per case, each margin the
/// delay against the best classical controller of the case (the controllers run on every
/// evaluation seed; the lookaheads' are on their own seeds), and the margins table naming it.
fn best_controller_section(section: &str, split: &dyn Fn(&str) -> Vec<String>) {
    let rows: Vec<Vec<String>> = section
        .lines()
        .filter(|l| {
            l.starts_with("| ") && !l.starts_with("| controller") && !l.starts_with("| case")
        })
        .map(split)
        .collect();
    let by_controller: Vec<&Vec<String>> = rows.iter().filter(|r| r.len() == 6).collect();
    let margins: Vec<&Vec<String>> = rows.iter().filter(|r| r.len() == 7).collect();
    assert_eq!(margins.len(), 5, "{section}");
    let names: Vec<&str> = by_controller.iter().map(|r| r[0].as_str()).collect();
    for want in [
        "learned (preset best)",
        "ppo",
        "ppo (study form)",
        "fixed",
        "webster",
        "gap-actuated",
        "lookahead-sampled (per second)",
        "floor (lookahead-clairvoyant)",
    ] {
        assert!(names.contains(&want), "{want} in {names:?}");
    }
    assert!(
        names
            .iter()
            .any(|n| n.starts_with("gap-actuated (max gap ")),
        "{names:?}"
    );
    let cell = |s: &str| -> (f64, f64) {
        let (d, m) = s.split_once(" (").unwrap();
        (
            d.parse().unwrap(),
            m.trim_end_matches("%)").parse().unwrap(),
        )
    };
    let learned_or_lookahead = |n: &str| {
        n.starts_with("learned")
            || n.starts_with("ppo")
            || n.starts_with("lookahead")
            || n.starts_with("floor")
    };
    for (k, m) in margins.iter().enumerate() {
        let classical: Vec<(&str, f64)> = by_controller
            .iter()
            .filter(|r| !learned_or_lookahead(&r[0]))
            .map(|r| (r[0].as_str(), cell(&r[k + 1]).0))
            .collect();
        assert!(classical.len() >= 7, "{classical:?}");
        let best = classical.iter().map(|c| c.1).fold(f64::INFINITY, f64::min);
        assert_eq!(m[2].parse::<f64>().unwrap(), best, "{m:?}");
        assert!(
            classical.iter().any(|c| c.0 == m[1] && c.1 == best),
            "{m:?}"
        );
        for r in by_controller
            .iter()
            .filter(|r| !r[0].starts_with("lookahead") && !r[0].starts_with("floor"))
        {
            let (d, margin) = cell(&r[k + 1]);
            assert!((margin - (d - best) / best * 100.0).abs() < 0.1, "{r:?}");
        }
        let learned = by_controller
            .iter()
            .find(|r| r[0] == "learned (preset best)")
            .unwrap();
        let (d, margin) = cell(&learned[k + 1]);
        assert_eq!(m[3].parse::<f64>().unwrap(), d, "{m:?}");
        assert_eq!(
            m[4].trim_end_matches('%').parse::<f64>().unwrap(),
            margin,
            "{m:?}"
        );
    }
}
