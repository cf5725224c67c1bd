//! A user's own intersection end to end: `scenario init` and `show` on a SUMO net, `simulate`
//! and `validate` on its route files on both simulators, the suite of intersections within
//! issue 12's tolerances, long ids on the SUMO backend, and a refusal on the native engine.

use std::path::{Path, PathBuf};
use std::process::Command;

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(p)
}

fn greentime(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_greentime"))
        .args(args)
        .current_dir(repo(""))
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn json(args: &[&str]) -> serde_json::Value {
    let (code, out, err) = greentime(args);
    assert_eq!(code, 0, "{args:?}: {err}");
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"))
}

/// Every case of scenarios/suite, one hour, seeds 0-2, the net's own program: native vs SUMO
/// within 3% (delay, queue, CO2, fuel) and 0.3% (throughput). `validate` fails otherwise.
#[test]
fn the_suite_agrees_with_sumo_within_the_tolerances() {
    let out = tempfile::tempdir().unwrap();
    let (code, stdout, err) = greentime(&[
        "validate",
        "--suite",
        "scenarios/suite",
        "--seeds",
        "0-2",
        "--out",
        out.path().to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stdout}\n{err}");
    assert!(stdout.contains("45 of 45 checks pass"), "{stdout}");
    for case in [
        "all-red",
        "cross-1lane",
        "cross-2lane",
        "cross-3lane",
        "five-leg",
        "heavy-vehicles",
        "permissive-left",
        "permissive-shared",
        "t-junction",
    ] {
        assert!(
            stdout.contains(&format!("scenarios/suite/{case}/demand.rou.xml")),
            "{case}"
        );
    }
    let csv = std::fs::read_to_string(out.path().join("validation.csv")).unwrap();
    assert_eq!(csv.lines().filter(|l| l.ends_with(",PASS")).count(), 45);
}

#[test]
fn init_show_and_simulate_a_user_net_on_both_simulators() {
    let dir = tempfile::tempdir().unwrap();
    let toml = dir.path().join("mine.toml");
    let net = repo("tests/fixtures/routes-t/net.net.xml");
    let (code, _, err) = greentime(&[
        "scenario",
        "init",
        "--net",
        net.to_str().unwrap(),
        "--tls",
        "C",
        "--out",
        toml.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&toml).unwrap();
    assert!(text.contains("offset_s = 7"), "{text}");
    assert!(text.contains(r#"transitions = [{ state = "yyyrrrrr", duration_s = 2 }, { state = "rrrrrrrr", duration_s = 2 }]"#), "{text}");
    let (code, shown, err) = greentime(&["scenario", "show", toml.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(
        shown.contains("native engine: supports this scenario's signal plan"),
        "{shown}"
    );
    assert!(
        shown.contains("    2: E2C_1 > C2S_0 (l), via :C_2_0; foes 4 5 6 7; yields to 5 6 7"),
        "{shown}"
    );
    // the written file and --net give the same run; both simulators the same vehicles
    let routes = repo("tests/fixtures/routes-t/demand.rou.xml");
    let common = [
        "--routes",
        routes.to_str().unwrap(),
        "--begin",
        "100",
        "--end",
        "700",
        "--controller",
        "program",
        "--format",
        "json",
    ];
    let from_file = json(
        &[
            &["simulate", "--scenario", toml.to_str().unwrap()],
            &common[..],
        ]
        .concat(),
    );
    let from_net = json(
        &[
            &["simulate", "--net", net.to_str().unwrap(), "--tls", "C"],
            &common[..],
        ]
        .concat(),
    );
    let on_sumo = json(
        &[
            &[
                "simulate",
                "--net",
                net.to_str().unwrap(),
                "--tls",
                "C",
                "--backend",
                "sumo",
            ],
            &common[..],
        ]
        .concat(),
    );
    assert_eq!(from_file["delay_s_per_veh"], from_net["delay_s_per_veh"]);
    assert_eq!(from_net["throughput_veh"], on_sumo["throughput_veh"]);
    // deterministic vehicle types: the two simulators agree exactly
    assert_eq!(from_net["delay_s_per_veh"], on_sumo["delay_s_per_veh"]);
    let (n, s) = (
        from_net["co2_g_per_veh"].as_f64().unwrap(),
        on_sumo["co2_g_per_veh"].as_f64().unwrap(),
    );
    assert!((n / s - 1.0).abs() < 1e-5, "CO2 {n} vs {s}");
}

#[test]
fn a_shared_lane_permissive_left_and_long_ids_run_on_both_backends() {
    let net = repo("tests/fixtures/long-ids/net.net.xml");
    let routes = repo("tests/fixtures/long-ids/demand.rou.xml");
    let tls = "cluster_junction_cut_from_a_city_scale_scenario_by_netconvert_000000001";
    let args = [
        "simulate",
        "--net",
        net.to_str().unwrap(),
        "--tls",
        tls,
        "--routes",
        routes.to_str().unwrap(),
        "--end",
        "600",
        "--controller",
        "program",
        "--format",
        "json",
    ];
    // the east left (link 2) is `g` from a lane it shares with the through movement: the
    // native engine models it (issue 13) and runs the net
    let native = json(&args);
    assert!(
        native["throughput_veh"].as_f64().unwrap() > 100.0,
        "{native}"
    );
    // SUMO runs it, with lane and detector ids over 64 bytes
    for controller in ["program", "gap-actuated"] {
        let mut a = args.to_vec();
        a[10] = controller;
        a.extend(["--backend", "sumo"]);
        let m = json(&a);
        assert!(
            m["throughput_veh"].as_f64().unwrap() > 100.0,
            "{controller}: {m}"
        );
    }
}

/// Issue 13: a PPO policy trained on the native engine at an intersection whose left turns
/// yield (`scenarios/suite/permissive-left`) evaluates on SUMO within 3% of its native delay.
#[test]
fn a_policy_trained_natively_with_permissive_lefts_evaluates_alike_on_sumo() {
    let dir = tempfile::tempdir().unwrap();
    let policy = dir.path().join("policy");
    let cfg = "scenarios/suite/permissive-left/run.sumocfg";
    let (code, _, err) = greentime(&[
        "train",
        "--sumocfg",
        cfg,
        "--timesteps",
        "20000",
        "--out",
        policy.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let delay = |backend: &str| {
        let m = json(&[
            "evaluate",
            "--policy",
            policy.to_str().unwrap(),
            "--sumocfg",
            cfg,
            "--seeds",
            "0-2",
            "--backend",
            backend,
            "--format",
            "json",
        ]);
        m["policy"]["delay_s_per_veh"].as_f64().unwrap()
    };
    let (native, sumo) = (delay("native"), delay("sumo"));
    assert!(
        (native - sumo).abs() / sumo < 0.03,
        "policy delay native {native:.3} vs SUMO {sumo:.3} s/veh"
    );
}
