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
