//! The `greentime` command end to end: determinism, outputs, and bad input.

use std::process::Command;

fn greentime(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_greentime"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn metrics(args: &[&str]) -> serde_json::Value {
    let (code, out, err) = greentime(args);
    assert_eq!(code, 0, "{err}");
    let mut v: serde_json::Value = serde_json::from_str(&out).unwrap();
    v.as_object_mut().unwrap().remove("wall_seconds");
    v
}

#[test]
fn same_seed_same_json_different_seed_differs() {
    let a = [
        "simulate",
        "--controller",
        "actuated",
        "--day",
        "fri",
        "--scale",
        "1.15",
        "--seed",
        "3",
        "--format",
        "json",
    ];
    let first = metrics(&a);
    assert_eq!(first, metrics(&a));
    let keys = [
        "delay_s_per_veh",
        "queue_veh",
        "throughput_veh",
        "co2_g_per_veh",
        "fuel_g_per_veh",
        "mean_green_s",
        "decisions",
        "sim_seconds",
    ];
    for k in keys {
        assert!(first[k].as_f64().unwrap().is_finite(), "{k}");
    }
    assert_eq!(first["sim_seconds"].as_f64(), Some(86_400.0));
    let mut b = a;
    b[8] = "4";
    let other = metrics(&b);
    assert_ne!(first["delay_s_per_veh"], other["delay_s_per_veh"]);
    assert_ne!(first["throughput_veh"], other["throughput_veh"]);
}

#[test]
fn out_dir_holds_metrics_and_hourly_series() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    let (code, _, err) = greentime(&["simulate", "--controller", "fixed", "--out", d]);
    assert_eq!(code, 0, "{err}");
    let hourly: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("hourly.json")).unwrap())
            .unwrap();
    let hours = hourly.as_array().unwrap();
    assert_eq!(hours.len(), 24);
    // the morning peak is busier than the night
    assert!(
        hours[7]["queue_veh"].as_f64().unwrap() > 3.0 * hours[3]["queue_veh"].as_f64().unwrap()
    );
    let csv = std::fs::read_to_string(dir.path().join("hourly.csv")).unwrap();
    assert_eq!(csv.lines().count(), 25);
    assert!(csv.starts_with("hour,delay_s_per_veh,queue_veh,mean_green_s,departed_veh"));
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("metrics.json")).unwrap())
            .unwrap();
    assert_eq!(m["mean_green_s"].as_f64(), Some(30.0));
    assert!(dir.path().join("metrics.csv").exists() && dir.path().join("greens.csv").exists());
}

#[test]
fn bad_input_is_one_clear_error_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("my.csv");
    std::fs::write(&csv, "day,start,NBL\nsun,00:00,1\n").unwrap();
    let cases: Vec<(Vec<String>, Vec<&str>)> = vec![
        (
            vec!["simulate".into(), "--day".into(), "someday".into()],
            vec!["--day", "someday", "weekday"],
        ),
        (
            vec!["simulate".into(), "--scale".into(), "-1".into()],
            vec!["--scale", "positive"],
        ),
        (
            vec!["simulate".into(), "--scale".into(), "0".into()],
            vec!["--scale", "positive"],
        ),
        (
            vec![
                "simulate".into(),
                "--counts".into(),
                csv.display().to_string(),
            ],
            vec!["my.csv", "line 1", "missing column `EBL`"],
        ),
        (
            vec![
                "simulate".into(),
                "--scenario".into(),
                "/nonexistent/s.toml".into(),
            ],
            vec!["/nonexistent/s.toml", "scenario TOML"],
        ),
        (
            vec![
                "simulate".into(),
                "--controller".into(),
                "actuated".into(),
                "--threshold".into(),
                "0".into(),
            ],
            vec!["--threshold"],
        ),
        (
            vec!["simulate".into(), "--green".into(), "90".into()],
            vec!["--green", "[15, 60]"],
        ),
        (
            vec![
                "simulate".into(),
                "--backend".into(),
                "sumo".into(),
                "--sumo-bin".into(),
                "/no/sumo".into(),
            ],
            vec!["/no/sumo", "pip install eclipse-sumo"],
        ),
    ];
    for (args, parts) in cases {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let (code, _, err) = greentime(&a);
        assert_eq!(code, 2, "{a:?}: {err}");
        assert!(!err.contains("panicked"), "{a:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{a:?}: one line: {err}");
        for p in parts {
            assert!(err.contains(p), "{a:?}: {err:?} lacks {p:?}");
        }
    }
}

#[test]
fn classical_baselines_run_on_both_backends() {
    for controller in ["webster", "max-pressure", "gap-actuated"] {
        let run = |backend: &str| {
            metrics(&[
                "simulate",
                "--controller",
                controller,
                "--backend",
                backend,
                "--day",
                "sun",
                "--scale",
                "3",
                "--horizon",
                "3600",
                "--format",
                "json",
            ])
        };
        let (native, sumo) = (run("native"), run("sumo"));
        let f = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap();
        assert!(
            f(&native, "throughput_veh") > 300.0,
            "{controller}: {native}"
        );
        let rel = |k: &str| (f(&native, k) - f(&sumo, k)).abs() / f(&sumo, k);
        assert!(
            rel("throughput_veh") < 0.02,
            "{controller}: {native} vs {sumo}"
        );
        assert!(
            rel("mean_green_s") < 0.1,
            "{controller}: {native} vs {sumo}"
        );
        for m in [&native, &sumo] {
            assert!(
                (15.0..=60.0).contains(&f(m, "mean_green_s")),
                "{controller}: {m}"
            );
        }
        if controller == "gap-actuated" {
            // vehicles keep arriving at ×3 night demand: some greens were extended
            assert!(f(&native, "mean_green_s") > 15.5, "{native}");
        }
    }
}

#[test]
fn webster_writes_its_hourly_plans() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("w");
    let (code, _, err) = greentime(&[
        "simulate",
        "--controller",
        "webster",
        "--horizon",
        "7200",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(out.join("webster-plan.csv")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 25, "a header and 24 hours");
    assert!(lines[0].starts_with("hour,flow_ratio_sum"));
    // 07:00 of the weekday: the morning peak needs a cycle above the 72-s minimum
    let peak: Vec<&str> = lines[8].split(',').collect();
    assert_eq!(peak[0], "7");
    assert!(peak[3].parse::<f64>().unwrap() > 72.0, "{}", lines[8]);
}

#[test]
fn baseline_options_are_checked() {
    for (args, needle) in [
        (
            vec!["--controller", "gap-actuated", "--max-gap", "-1"],
            "--max-gap",
        ),
        (
            vec!["--controller", "max-pressure", "--pressure-threshold", "0"],
            "--pressure-threshold",
        ),
    ] {
        let mut all = vec!["simulate"];
        all.extend(args);
        let (code, _, err) = greentime(&all);
        assert_ne!(code, 0);
        assert!(
            err.contains(needle) && err.contains("not a positive"),
            "{err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn saturation_flow_prints_every_lane() {
    let (code, out, err) = greentime(&["saturation-flow"]);
    assert_eq!(code, 0, "{err}");
    for lane in ["N2C_0", "E2C_1", "W2C_3"] {
        let line = out
            .lines()
            .find(|l| l.trim_start().starts_with(lane))
            .unwrap();
        let veh_per_h: f64 = line.split_whitespace().nth(1).unwrap().parse().unwrap();
        assert!((1200.0..2200.0).contains(&veh_per_h), "{line}");
    }
}

#[test]
fn validate_compares_both_backends_and_its_verdicts_follow_the_tolerances() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("v");
    let (code, _, err) = greentime(&[
        "validate",
        "--quick",
        "--baselines",
        "--seeds",
        "0",
        "--horizon",
        "1800",
        "--jobs",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    let csv = std::fs::read_to_string(out.join("validation.csv")).unwrap();
    let md = std::fs::read_to_string(out.join("validation.md")).unwrap();
    let mut rows = csv::Reader::from_reader(csv.as_bytes());
    let header = rows.headers().unwrap().clone();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let mut failures = 0;
    let mut seen = std::collections::BTreeSet::new();
    for row in rows.records() {
        let row = row.unwrap();
        let num = |name: &str| row[col(name)].parse::<f64>().unwrap();
        let (native, sumo, rel, tol) = (
            num("native_mean"),
            num("sumo_mean"),
            num("rel_diff"),
            num("tolerance"),
        );
        assert!(native > 0.0 && sumo > 0.0, "{row:?}");
        assert!(((native - sumo) / sumo - rel).abs() < 1e-12, "{row:?}");
        let pass = rel.abs() <= tol;
        assert_eq!(&row[col("result")], if pass { "PASS" } else { "FAIL" });
        failures += usize::from(!pass);
        seen.insert((
            row[col("controller")].to_string(),
            row[col("metric")].to_string(),
        ));
    }
    // five controllers × five metrics on the one quick case
    assert_eq!(seen.len(), 25, "{seen:?}");
    for c in [
        "fixed",
        "actuated",
        "webster",
        "max-pressure",
        "gap-actuated",
    ] {
        assert!(
            seen.contains(&(c.to_string(), "delay_s_per_veh".to_string())),
            "{c}"
        );
    }
    assert!(
        md.contains(&format!("{} of 25 checks pass", 25 - failures)),
        "{md}"
    );
    // its runs are `simulate`'s: the same controller options, the same numbers
    for (controller, backend) in [("actuated", "sumo"), ("max-pressure", "native")] {
        let direct = metrics(&[
            "simulate",
            "--controller",
            controller,
            "--backend",
            backend,
            "--horizon",
            "1800",
            "--seed",
            "0",
            "--format",
            "json",
        ]);
        let column = if backend == "sumo" {
            "sumo_mean"
        } else {
            "native_mean"
        };
        let row = csv::Reader::from_reader(csv.as_bytes())
            .records()
            .map(Result::unwrap)
            .find(|r| &r[col("controller")] == controller && &r[col("metric")] == "delay_s_per_veh")
            .unwrap();
        // (serde_json's float parsing may be one ulp off)
        let (v, d) = (
            row[col(column)].parse::<f64>().unwrap(),
            direct["delay_s_per_veh"].as_f64().unwrap(),
        );
        assert!(
            (v - d).abs() <= 1e-12 * d,
            "{controller} on {backend}: {v} vs {d}"
        );
    }
    // exits non-zero exactly when a check fails
    assert_eq!(code == 0, failures == 0, "{err}");
}

#[test]
fn validate_passes_on_a_short_case_of_the_default_scenario() {
    // the default scenario and vehicle type (σ = 0.5), fixed and actuated, one night hour, two
    // seeds: native and SUMO must agree within validate's tolerances
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("v");
    let (code, stdout, err) = greentime(&[
        "validate",
        "--quick",
        "--seeds",
        "0-1",
        "--horizon",
        "3600",
        "--jobs",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stdout}{err}");
    assert!(stdout.contains("10 of 10 checks pass"), "{stdout}");
    let csv = std::fs::read_to_string(out.join("validation.csv")).unwrap();
    let mut rows = csv::Reader::from_reader(csv.as_bytes());
    let header = rows.headers().unwrap().clone();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    // every metric compared, CO2 and fuel included, each with its tolerance
    let tolerances = [
        ("delay_s_per_veh", 0.03),
        ("queue_veh", 0.03),
        ("throughput_veh", 0.003),
        ("co2_g_per_veh", 0.03),
        ("fuel_g_per_veh", 0.03),
    ];
    let mut seen = Vec::new();
    for row in rows.records() {
        let row = row.unwrap();
        let num = |name: &str| row[col(name)].parse::<f64>().unwrap();
        let metric = &row[col("metric")];
        let (_, tol) = tolerances
            .iter()
            .find(|(m, _)| *m == metric)
            .unwrap_or_else(|| panic!("unexpected metric {metric}"));
        assert_eq!(num("tolerance"), *tol, "{row:?}");
        let (native, sumo) = (num("native_mean"), num("sumo_mean"));
        assert!(
            ((native - sumo) / sumo).abs() <= *tol,
            "native {native} vs SUMO {sumo}: {row:?}"
        );
        assert_eq!(&row[col("result")], "PASS", "{row:?}");
        seen.push((row[col("controller")].to_string(), metric.to_string()));
    }
    let expected: Vec<(String, String)> = ["fixed", "actuated"]
        .iter()
        .flat_map(|c| tolerances.map(|(m, _)| (c.to_string(), m.to_string())))
        .collect();
    assert_eq!(seen, expected);
}

#[test]
fn tune_gap_actuated_tables_the_runs_simulate_gives() {
    let dir = tempfile::tempdir().unwrap();
    let csv_path = dir.path().join("gap.csv");
    let (code, out, err) = greentime(&[
        "tune-gap-actuated",
        "--day",
        "fri",
        "--scale",
        "1.3",
        "--horizon",
        "7200",
        "--seeds",
        "0,1",
        "--grid",
        "1,2,6",
        "--out",
        csv_path.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("max gap search"), "{out}");
    let mut r = csv::Reader::from_path(&csv_path).unwrap();
    assert_eq!(r.headers().unwrap().get(0), Some("max_gap_s"));
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
    assert_eq!(rows.len(), 3);
    // each row is the mean of the same runs `simulate` gives
    for row in &rows {
        let gap = &row[0];
        let delay: f64 = row[1].parse().unwrap();
        let mut sum = 0.0;
        for seed in ["0", "1"] {
            let m = metrics(&[
                "simulate",
                "--controller",
                "gap-actuated",
                "--max-gap",
                gap,
                "--day",
                "fri",
                "--scale",
                "1.3",
                "--horizon",
                "7200",
                "--seed",
                seed,
                "--format",
                "json",
            ]);
            sum += m["delay_s_per_veh"].as_f64().unwrap();
        }
        assert!(
            (delay - sum / 2.0).abs() < 1e-9,
            "max gap {gap}: {delay} vs {}",
            sum / 2.0
        );
    }
    // a longer max gap holds greens longer
    let green = |i: usize| rows[i][4].parse::<f64>().unwrap();
    assert!(green(0) < green(1) && green(1) < green(2));
    assert!(out.contains("best max gap = "), "{out}");
}

#[test]
fn lookahead_beats_its_base_on_both_backends() {
    // four hours from midnight at ×1.3; the lookahead's twin is native on either backend
    let delay = |controller: &str, backend: &str| {
        metrics(&[
            "simulate",
            "--controller",
            controller,
            "--max-gap",
            "2",
            "--day",
            "weekday",
            "--scale",
            "1.3",
            "--horizon",
            "14400",
            "--backend",
            backend,
            "--format",
            "json",
        ])["delay_s_per_veh"]
            .as_f64()
            .unwrap()
    };
    for backend in ["native", "sumo"] {
        let (base, lookahead) = (delay("gap-actuated", backend), delay("lookahead", backend));
        assert!(
            lookahead < 0.95 * base,
            "{backend}: lookahead {lookahead} vs gap-actuated {base} s/veh"
        );
    }
    // the same run twice: the same decisions
    assert_eq!(delay("lookahead", "native"), delay("lookahead", "native"));
    let (code, _, err) = greentime(&["simulate", "--controller", "gap-actuated", "--futures", "3"]);
    assert_ne!(code, 0, "{err}");
    assert!(err.contains("--futures"), "{err}");
}

#[test]
fn extend_policy_warm_started_from_gap_actuation_decides_like_it() {
    let dir = tempfile::tempdir().unwrap();
    let policy = dir.path().join("extend");
    let case = ["--day", "weekday", "--scale", "1.3", "--horizon", "21600"];
    let mut train = vec![
        "train",
        "--action",
        "extend",
        "--imitate",
        "gap-actuated",
        "--imitate-days",
        "4",
        "--imitate-epochs",
        "30",
        "--timesteps",
        "256",
        "--n-steps",
        "256",
        "--batch-size",
        "64",
        "--learning-rate",
        "1e-6",
        "--log-std-init",
        "-3",
        "--out",
    ];
    train.push(policy.to_str().unwrap());
    train.extend(case);
    let (code, _, err) = greentime(&train);
    assert_eq!(code, 0, "{err}");
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(policy.join("manifest.json")).unwrap())
            .unwrap();
    assert_eq!(
        manifest["metadata"]["action_mode"],
        serde_json::json!({"extend": {"decision_interval_s": 1}})
    );
    // the clone (PPO barely moved it) delays traffic as its teacher does
    let mut sim = vec!["simulate", "--seed", "0", "--format", "json"];
    sim.extend(case);
    let with = |extra: &[&str]| {
        let mut a = sim.clone();
        a.extend(extra);
        metrics(&a)["delay_s_per_veh"].as_f64().unwrap()
    };
    let cloned = with(&[
        "--controller",
        "policy",
        "--policy",
        policy.to_str().unwrap(),
    ]);
    let teacher = with(&["--controller", "gap-actuated", "--max-gap", "2"]);
    assert!(
        (cloned / teacher - 1.0).abs() < 0.03,
        "cloned policy {cloned} vs gap-actuated {teacher} s/veh"
    );
    // imitation is the extend task's
    let (code, _, err) = greentime(&["train", "--imitate", "gap-actuated", "--out", "x"]);
    assert_ne!(code, 0);
    assert!(err.contains("--action extend"), "{err}");
}

#[test]
fn evaluate_with_every_baseline_tunes_them_and_shows_the_floor() {
    let (code, out, err) = greentime(&[
        "evaluate",
        "--policy",
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../policies/weekday-per-second"
        ),
        "--baselines",
        "all",
        "--horizon",
        "3600",
        "--seeds",
        "0",
        "--format",
        "json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let names: Vec<&String> = v.as_object().unwrap().keys().collect();
    assert_eq!(names.len(), 9, "{names:?}");
    let find = |prefix: &str| {
        let (_, m) = v
            .as_object()
            .unwrap()
            .iter()
            .find(|(k, _)| k.starts_with(prefix))
            .unwrap_or_else(|| panic!("no {prefix} in {names:?}"));
        assert!(m["delay_s_per_veh_std"].is_number(), "{m}");
        m["delay_s_per_veh"].as_f64().unwrap()
    };
    let floor = find("floor (lookahead-clairvoyant)");
    let gap = find("gap-actuated (max gap ");
    for name in [
        "policy",
        "fixed",
        "actuated",
        "actuated (T = ",
        "webster",
        "max-pressure (T = ",
        "lookahead-sampled",
    ] {
        let d = find(name);
        assert!(floor < d, "the floor {floor} is not below {name} {d}");
    }
    assert!(
        floor < 0.9 * gap,
        "floor {floor} vs tuned gap-actuated {gap}"
    );
}
