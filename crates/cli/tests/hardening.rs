//! The command line under hostile conditions: closed or full stdout, signals while SUMO starts.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn greentime() -> Command {
    Command::new(env!("CARGO_BIN_EXE_greentime"))
}

const POLICY: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../policies/weekday-per-second"
);

/// Commands that print to stdout, each quick.
fn printing_commands(out: &Path) -> Vec<Vec<String>> {
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    vec![
        s(&["simulate", "--horizon", "900"]),
        s(&["simulate", "--horizon", "900", "--format", "json"]),
        s(&[
            "evaluate",
            "--policy",
            POLICY,
            "--seeds",
            "0",
            "--horizon",
            "900",
        ]),
        s(&[
            "export-sumo",
            "--horizon",
            "900",
            "--out",
            out.to_str().unwrap(),
        ]),
    ]
}

#[test]
fn a_closed_stdout_ends_quietly_with_status_141() {
    let dir = tempfile::tempdir().unwrap();
    for args in printing_commands(&dir.path().join("export")) {
        // a pipe whose reader is gone before greentime starts
        let mut fds = [0; 2];
        // SAFETY: pipe fills two new descriptors, which we own from here
        assert_eq!(unsafe { libc::pipe(fds.as_mut_ptr()) }, 0);
        let (read, write) = unsafe {
            use std::os::fd::FromRawFd as _;
            (
                std::os::fd::OwnedFd::from_raw_fd(fds[0]),
                std::os::fd::OwnedFd::from_raw_fd(fds[1]),
            )
        };
        drop(read);
        let out = greentime()
            .args(&args)
            .stdout(Stdio::from(write))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(141), "{args:?}: {err}");
        assert!(err.is_empty(), "{args:?}: quiet, not {err:?}");
    }
}

#[test]
fn a_full_stdout_is_one_error_naming_stdout() {
    let dir = tempfile::tempdir().unwrap();
    for args in printing_commands(&dir.path().join("export")) {
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap();
        let out = greentime().args(&args).stdout(full).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
        assert!(
            err.contains("stdout") && err.contains("No space left"),
            "{args:?}: {err}"
        );
    }
}

/// (pid, parent pid, command line) of every process.
fn processes() -> Vec<(u32, u32, String)> {
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let stat = std::fs::read_to_string(e.path().join("stat")).unwrap_or_default();
        // pid (comm) state ppid ...: comm may hold spaces, so split after the last ')'
        let after = stat.rsplit_once(')').map_or("", |(_, r)| r);
        let mut fields = after.split_whitespace();
        let state = fields.next().unwrap_or("");
        let ppid = fields.next().and_then(|p| p.parse().ok()).unwrap_or(0);
        if state == "Z" {
            continue; // exited, waiting to be reaped: not running
        }
        let cmdline = std::fs::read(e.path().join("cmdline")).unwrap_or_default();
        let cmdline = String::from_utf8_lossy(&cmdline).replace('\0', " ");
        out.push((pid, ppid, cmdline));
    }
    out
}

/// Running processes whose command line names `dir` (the temporary folders of one run).
fn naming(dir: &Path) -> Vec<(u32, u32, String)> {
    let d = dir.to_str().unwrap();
    processes()
        .into_iter()
        .filter(|(_, _, c)| c.contains(d))
        .collect()
}

/// xorshift64*, seeded from the clock (the seed is printed on failure).
struct Rng(u64);

impl Rng {
    fn below(&mut self, n: u64) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) % n
    }
}

fn wait_until(limit: Duration, mut done: impl FnMut() -> bool) -> bool {
    let end = Instant::now() + limit;
    while Instant::now() < end {
        if done() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    done()
}

#[test]
fn killing_greentime_while_sumo_starts_leaves_no_sumo_and_sigterm_no_folder() {
    let seed = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64
        | 1;
    let mut rng = Rng(seed);
    let base = tempfile::tempdir().unwrap();
    let started = Instant::now();
    let mut sumo_seen = 0;
    for trial in 0..20 {
        let tmp: PathBuf = base.path().join(format!("t{trial}"));
        std::fs::create_dir(&tmp).unwrap();
        let term = trial % 2 == 0;
        let mut child = greentime()
            .args([
                "simulate",
                "--backend",
                "sumo",
                "--horizon",
                "3600",
                "--format",
                "json",
            ])
            .env("TMPDIR", &tmp)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let pid = child.id();
        // half the trials: a moment after greentime starts (finding sumo, writing its files,
        // sumo loading, connecting); the other half: a moment after sumo was started
        let ctx = format!("seed {seed}, trial {trial}");
        if trial % 4 < 2 {
            std::thread::sleep(Duration::from_millis(rng.below(450)));
        } else {
            let up = wait_until(Duration::from_secs(10), || {
                naming(&tmp)
                    .iter()
                    .any(|(_, _, c)| c.contains("--remote-port"))
            });
            assert!(up, "{ctx}: sumo never started");
            std::thread::sleep(Duration::from_millis(rng.below(150)));
        }
        let children: Vec<u32> = processes()
            .into_iter()
            .filter(|(_, ppid, c)| *ppid == pid && c.contains("sumo"))
            .map(|(p, _, _)| p)
            .collect();
        sumo_seen += children.len();
        let sig = if term { libc::SIGTERM } else { libc::SIGKILL };
        // SAFETY: a signal to our own child
        unsafe { libc::kill(pid as libc::pid_t, sig) };
        let status = child.wait().unwrap();
        use std::os::unix::process::ExitStatusExt as _;
        if term {
            // the run may have got as far as connecting, never to the end of the hour
            assert_eq!(status.code(), Some(143), "{ctx}: {status}");
        } else {
            assert_eq!(status.signal(), Some(libc::SIGKILL), "{ctx}: {status}");
        }
        let gone = wait_until(Duration::from_secs(3), || {
            naming(&tmp).is_empty()
                && children
                    .iter()
                    .all(|c| !processes().iter().any(|(p, _, _)| p == c))
        });
        if !gone {
            let left = naming(&tmp);
            for (p, _, _) in &left {
                // SAFETY: ends a process this test's greentime left behind
                unsafe { libc::kill(*p as libc::pid_t, libc::SIGKILL) };
            }
            panic!(
                "{ctx}: left behind after {}: {left:?}",
                if term { "SIGTERM" } else { "SIGKILL" }
            );
        }
        if term {
            let left: Vec<_> = std::fs::read_dir(&tmp).unwrap().flatten().collect();
            assert!(left.is_empty(), "{ctx}: temporary folders left: {left:?}");
        }
    }
    // the trials did catch sumo starting
    assert!(
        sumo_seen >= 8,
        "seed {seed}: sumo seen in {sumo_seen} trials"
    );
    assert!(started.elapsed() < Duration::from_secs(60));
}

#[test]
fn a_sumo_home_pointing_nowhere_is_an_error_naming_it() {
    let out = greentime()
        .args(["simulate", "--backend", "sumo", "--horizon", "60"])
        .env("SUMO_HOME", "/nonexistent/sumo-home")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("SUMO_HOME is /nonexistent/sumo-home, which is not a directory"),
        "{err}"
    );
    // a SUMO_HOME without a sumo in it: a warning, then the other places
    let dir = tempfile::tempdir().unwrap();
    let out = greentime()
        .args(["simulate", "--backend", "sumo", "--horizon", "60"])
        .env("SUMO_HOME", dir.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(
        err.contains("warning: SUMO_HOME is") && err.contains("is not a runnable sumo"),
        "{err}"
    );
}

/// Runs greentime; (exit code, stderr, peak resident memory in bytes, seconds).
fn run_measured(args: &[&str]) -> (Option<i32>, String, u64, f64) {
    let dir = tempfile::tempdir().unwrap();
    let err_path = dir.path().join("stderr");
    let t = Instant::now();
    #[allow(clippy::zombie_processes)] // reaped by wait4 below
    let child = greentime()
        .args(args)
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&err_path).unwrap())
        .spawn()
        .unwrap();
    let pid = child.id() as libc::pid_t;
    let (done_tx, done_rx) = std::sync::mpsc::channel::<()>();
    // a run that does not end within 30 s is killed (the test then fails on its status)
    let watchdog = std::thread::spawn(move || {
        if done_rx.recv_timeout(Duration::from_secs(30)).is_err() {
            // SAFETY: our own child, not yet waited for
            unsafe { libc::kill(pid, libc::SIGKILL) };
        }
    });
    let mut status = 0;
    // SAFETY: wait4 on our own child; rusage is plain data
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let r = unsafe { libc::wait4(child.id() as libc::pid_t, &mut status, 0, &mut usage) };
    assert!(r > 0);
    let _ = done_tx.send(());
    watchdog.join().unwrap();
    let code = libc::WIFEXITED(status).then(|| libc::WEXITSTATUS(status));
    let err = std::fs::read_to_string(&err_path).unwrap();
    // ru_maxrss is in KiB on Linux
    (
        code,
        err,
        usage.ru_maxrss as u64 * 1024,
        t.elapsed().as_secs_f64(),
    )
}

#[test]
fn demand_near_the_cap_runs_in_bounded_memory_and_past_it_is_refused_at_once() {
    const GIB: u64 = 1 << 30;
    // the first hour of the weekday at ×780: ~398,000 vehicles, almost all waiting to enter
    let (code, err, rss, _) = run_measured(&["simulate", "--horizon", "3600", "--scale", "780"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(rss < 2 * GIB, "{rss} bytes");
    let dir = tempfile::tempdir().unwrap();
    let big = dir.path().join("big.csv");
    let week = include_str!("../../../data/second-ring-road-week.csv");
    let mut lines: Vec<String> = week.lines().map(str::to_string).collect();
    let mut cells: Vec<&str> = lines[5].split(',').collect();
    cells[9] = "1000000000000";
    lines[5] = cells.join(",");
    std::fs::write(&big, lines.join("\n")).unwrap();
    for (args, needle) in [
        (
            vec!["simulate", "--scale", "1e9"],
            "at most 400000 vehicles per run",
        ),
        (
            vec!["simulate", "--scale", "800", "--horizon", "3600"],
            "at most 400000 vehicles per run",
        ),
        (
            vec!["simulate", "--counts", big.to_str().unwrap()],
            "big.csv",
        ),
        (
            vec!["simulate", "--horizon", "4294967295"],
            "longer than the day the counts describe",
        ),
        (
            vec!["simulate", "--horizon", "172800"],
            "expected at most 86400",
        ),
        (
            vec![
                "train",
                "--scale",
                "1e9",
                "--out",
                dir.path().to_str().unwrap(),
            ],
            "at most 400000 vehicles per run",
        ),
    ] {
        let (code, err, rss, secs) = run_measured(&args);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
        assert!(
            rss < GIB / 4 && secs < 5.0,
            "{args:?}: {rss} bytes, {secs} s"
        );
    }
}

#[test]
fn a_policy_with_nan_weights_is_refused_not_run_as_a_fixed_plan() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("nan-policy");
    std::fs::create_dir(&p).unwrap();
    for f in ["manifest.json", "policy.safetensors"] {
        std::fs::copy(Path::new(POLICY).join(f), p.join(f)).unwrap();
    }
    let weights = p.join("policy.safetensors");
    let mut bytes = std::fs::read(&weights).unwrap();
    let n = bytes.len();
    bytes[n - 4..].copy_from_slice(&f32::NAN.to_le_bytes());
    std::fs::write(&weights, &bytes).unwrap();
    // the manifest's checksum made to match: only the values are wrong
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in &bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    let manifest = p.join("manifest.json");
    let mut m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&manifest).unwrap()).unwrap();
    m["weights"]["fnv1a64"] = format!("{h:016x}").into();
    std::fs::write(&manifest, m.to_string()).unwrap();
    for args in [
        vec![
            "evaluate",
            "--policy",
            p.to_str().unwrap(),
            "--seeds",
            "0",
            "--horizon",
            "600",
        ],
        vec![
            "simulate",
            "--controller",
            "policy",
            "--policy",
            p.to_str().unwrap(),
            "--horizon",
            "600",
        ],
    ] {
        let out = greentime().args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains("policy.safetensors") && err.contains("NaN"),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn options_that_would_be_misread_or_ignored_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t");
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (
            vec!["simulate", "--seed", "-1"],
            vec!["--seed", "`-1` is not a seed", "whole number"],
        ),
        (
            vec!["simulate", "--horizon", "-5"],
            vec!["--horizon", "`-5` is not a number of seconds", "1 to 86400"],
        ),
        (
            vec!["simulate", "--green", "22.5"],
            vec!["--green", "22.5 s is not a whole number", "22 or 23"],
        ),
        (
            vec!["simulate", "--controller", "actuated", "--policy", POLICY],
            vec!["--policy is for --controller policy", "actuated"],
        ),
        (
            vec!["evaluate", "--policy", POLICY, "--seeds", "3,1,3"],
            vec!["--seeds", "lists seed 3 twice"],
        ),
        (
            vec!["tune-actuated", "--seeds", "0-4,2"],
            vec!["--seeds", "lists seed 2 twice"],
        ),
        (
            vec!["train", "--timesteps", "0", "--out", out.to_str().unwrap()],
            vec!["--timesteps 0", "nothing would be trained"],
        ),
        (
            vec!["validate", "--jobs", "0", "--out", out.to_str().unwrap()],
            vec!["--jobs 0", "at least one"],
        ),
        (
            vec!["bench", "--repeat", "0"],
            vec!["--repeat 0", "at least one timed run"],
        ),
        (
            vec!["evaluate", "--policy", POLICY, "--threshold", "-1"],
            vec!["--threshold", "-1 is not a positive"],
        ),
        (
            vec![
                "train",
                "--learning-rate",
                "-1",
                "--out",
                out.to_str().unwrap(),
            ],
            vec!["learning_rate must be > 0, got -1"],
        ),
    ];
    for (args, parts) in cases {
        let o = greentime().args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(err.starts_with("error: "), "{args:?}: {err}");
        for p in parts {
            assert!(err.contains(p), "{args:?}: {err:?} lacks {p:?}");
        }
    }
    // nothing was trained or validated into the folder
    assert!(!out.exists());
}

fn run(args: &[&str]) -> (Option<i32>, String, String) {
    let o = greentime().args(args).output().unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn an_unwritable_out_fails_before_the_run_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("a-file");
    std::fs::write(&file, "x").unwrap();
    // a folder with one of the result names taken by a directory
    let blocked = tmp.path().join("blocked");
    std::fs::create_dir_all(blocked.join("metrics.csv")).unwrap();
    let f = file.to_str().unwrap();
    let b = blocked.to_str().unwrap();
    let svg = file.join("curve.svg");
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (vec!["simulate", "--out", f], vec!["a-file", "it is a file"]),
        (
            vec!["simulate", "--out", b],
            vec!["metrics.csv", "in the way"],
        ),
        (
            vec!["evaluate", "--policy", POLICY, "--out", f],
            vec!["a-file", "it is a file"],
        ),
        (
            vec!["tune-actuated", "--out", b],
            vec!["blocked", "it is a directory"],
        ),
        (
            vec!["validate", "--out", f, "--seeds", "0"],
            vec!["a-file", "it is a file"],
        ),
        (
            vec![
                "learning-curve",
                "--policy",
                POLICY,
                "--baselines",
                "false",
                "--out",
                svg.to_str().unwrap(),
            ],
            vec!["curve.svg", "cannot write"],
        ),
    ];
    for (args, parts) in cases {
        let t = Instant::now();
        let (code, out, err) = run(&args);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        // a full day of evaluation or validation takes far longer
        assert!(t.elapsed() < Duration::from_secs(3), "{args:?}: ran first");
        assert!(out.is_empty(), "{args:?}: {out}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
        for p in parts {
            assert!(err.contains(p), "{args:?}: {err:?} lacks {p:?}");
        }
    }
    let left: Vec<_> = std::fs::read_dir(&blocked)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left, ["metrics.csv"], "nothing written next to the block");
}

#[test]
fn a_reused_out_keeps_no_stale_files_and_each_file_says_what_made_it() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("out");
    let ds = d.to_str().unwrap();
    let common = ["--horizon", "3600", "--day", "fri", "--scale", "1.1"];
    let mut a = vec!["simulate", "--controller", "webster", "--out", ds];
    a.extend(common);
    assert_eq!(run(&a).0, Some(0));
    assert!(d.join("webster-plan.csv").exists());
    let mut a = vec![
        "simulate",
        "--controller",
        "fixed",
        "--seed",
        "7",
        "--out",
        ds,
    ];
    a.extend(common);
    let (code, _, err) = run(&a);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        !d.join("webster-plan.csv").exists(),
        "webster's plan is not fixed-time's"
    );
    let json = |p: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    };
    let m = json(&d.join("metrics.json"));
    let p = &m["provenance"];
    assert_eq!(p["command"], "simulate");
    assert_eq!(p["controller"], "fixed");
    assert_eq!(p["backend"], "native");
    assert_eq!(p["day"], "fri");
    assert_eq!(p["scale"], 1.1);
    assert_eq!(p["seed"], 7);
    assert_eq!(p["horizon_s"], 3600);
    assert_eq!(p["greentime_version"], env!("CARGO_PKG_VERSION"));
    for k in ["scenario_fingerprint", "counts_fingerprint"] {
        assert_eq!(p[k].as_str().map(str::len), Some(16), "{k}: {p}");
    }
    assert!(m["delay_s_per_veh"].as_f64().unwrap() > 0.0);
    // every file has its record; the stale one's is gone
    let record = json(&d.join("provenance.json"));
    for f in [
        "metrics.json",
        "metrics.csv",
        "hourly.json",
        "hourly.csv",
        "greens.csv",
    ] {
        assert_eq!(record["files"][f], *p, "{f}");
    }
    assert!(record["files"].get("webster-plan.csv").is_none());
    let csv = std::fs::read_to_string(d.join("metrics.csv")).unwrap();
    let mut rows = csv::Reader::from_reader(csv.as_bytes());
    let header = rows.headers().unwrap().clone();
    let row = rows.records().next().unwrap().unwrap();
    let col = |k: &str| &row[header.iter().position(|h| h == k).unwrap()];
    assert_eq!(col("controller"), "fixed");
    assert_eq!(col("day"), "fri");
    assert_eq!(col("seed"), "7");
    assert_eq!(col("counts_fingerprint"), p["counts_fingerprint"]);
    // evaluate into the same folder: its files join the record, the others keep theirs
    let (code, _, err) = run(&[
        "evaluate",
        "--policy",
        POLICY,
        "--seeds",
        "0",
        "--horizon",
        "600",
        "--out",
        ds,
    ]);
    assert_eq!(code, Some(0), "{err}");
    let record = json(&d.join("provenance.json"));
    assert_eq!(record["files"]["evaluation.csv"]["command"], "evaluate");
    assert_eq!(
        record["files"]["evaluation.csv"]["seeds"],
        serde_json::json!([0])
    );
    assert_eq!(record["files"]["hourly.csv"]["controller"], "fixed");
    let e = json(&d.join("evaluation.json"));
    assert_eq!(e["provenance"]["policy"], POLICY);
    assert!(e["fixed"]["delay_s_per_veh"].as_f64().is_some());
    let names: Vec<String> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        names.iter().all(|n| !n.starts_with('.')),
        "temporary files left: {names:?}"
    );
}

#[test]
fn reproduce_confirming_on_sumo_checks_sumo_before_training() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("r");
    let t = Instant::now();
    let (code, _, err) = run(&[
        "reproduce",
        "--quick",
        "--confirm-on-sumo",
        "--sumo-bin",
        "/no/sumo",
        "--out",
        d.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("--confirm-on-sumo needs SUMO") && err.contains("/no/sumo"),
        "{err}"
    );
    assert!(t.elapsed() < Duration::from_secs(5));
    assert!(!d.join("policies").exists(), "nothing trained");
}

#[test]
fn reproduce_refuses_lookahead_seeds_it_does_not_evaluate_before_training() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("r");
    let t = Instant::now();
    let (code, _, err) = run(&[
        "reproduce",
        "--quick",
        "--eval-seeds",
        "0-1",
        "--lookahead-seeds",
        "1,7",
        "--out",
        d.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("lookahead seed 7 is not an evaluation seed ([0, 1])"),
        "{err}"
    );
    assert!(t.elapsed() < Duration::from_secs(5));
    assert!(!d.join("policies").exists(), "nothing trained");
}

#[test]
fn ctrl_c_reaching_greentime_and_sumo_ends_with_130_and_no_error() {
    use std::os::unix::process::CommandExt as _;
    let base = tempfile::tempdir().unwrap();
    for trial in 0..4 {
        let tmp = base.path().join(format!("t{trial}"));
        std::fs::create_dir(&tmp).unwrap();
        let err_path = base.path().join(format!("err{trial}"));
        let mut child = greentime()
            .args(["simulate", "--backend", "sumo", "--horizon", "3600"])
            .env("TMPDIR", &tmp)
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(&err_path).unwrap())
            // its own process group, as a shell's foreground job
            .process_group(0)
            .spawn()
            .unwrap();
        let pgid = child.id() as libc::pid_t;
        let up = wait_until(Duration::from_secs(10), || {
            naming(&tmp)
                .iter()
                .any(|(_, _, c)| c.contains("--remote-port"))
        });
        assert!(up, "trial {trial}: sumo never started");
        std::thread::sleep(Duration::from_millis(40 * trial));
        // SAFETY: SIGINT to the process group of our own child (what Ctrl-C does)
        unsafe { libc::kill(-pgid, libc::SIGINT) };
        let status = child.wait().unwrap();
        let err = std::fs::read_to_string(&err_path).unwrap();
        assert_eq!(status.code(), Some(130), "trial {trial}: {status}: {err}");
        assert!(!err.contains("error"), "trial {trial}: {err}");
        assert!(wait_until(Duration::from_secs(3), || naming(&tmp).is_empty()));
        assert_eq!(std::fs::read_dir(&tmp).unwrap().count(), 0, "trial {trial}");
    }
}
