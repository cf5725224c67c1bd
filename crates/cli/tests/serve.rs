//! `serve` and `field` end to end over real brokers: the embedded one and Mosquitto (Debian's
//! package, installed by scripts/setup.sh). Servers bind 127.0.0.1 on free ports, and every
//! child is killed when its guard drops, so none outlives a test.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

/// A child process killed (and reaped) on drop.
struct Guard(Child);

impl Drop for Guard {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_greentime")
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// Starts `serve` with `args` and waits for its subscription; returns it, its HTTP address and
/// the rest of its stderr lines.
fn start_serve(args: &[&str]) -> (Guard, String, mpsc::Receiver<String>) {
    let mut child = Command::new(bin())
        .arg("serve")
        .args(["--http", "127.0.0.1:0"])
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let guard = Guard(child);
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                return;
            }
        }
    });
    let mut http = None;
    loop {
        let line = rx
            .recv_timeout(Duration::from_secs(20))
            .expect("serve came up");
        if let Some(a) = line.strip_prefix("http: listening on ") {
            http = Some(a.to_string());
        }
        if line.starts_with("mqtt: subscribed") {
            break;
        }
    }
    (guard, http.expect("an HTTP address"), rx)
}

fn get(addr: &str, path: &str) -> String {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    write!(s, "GET {path} HTTP/1.0\r\nHost: x\r\n\r\n").unwrap();
    let mut out = String::new();
    s.read_to_string(&mut out).unwrap();
    out
}

fn json_of(args: &[&str]) -> serde_json::Value {
    let out = Command::new(bin()).args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    v.as_object_mut().unwrap().remove("wall_seconds");
    v
}

/// `field` against the serve on `broker` gives `simulate`'s metrics; returns its envelope.
fn loopback(broker: &str, backend: &str, controller: &[&str], horizon: &str) -> serde_json::Value {
    let common = ["--horizon", horizon, "--seed", "4", "--format", "json"];
    let mut field = json_of(
        &[
            &["field", "--broker", broker, "--backend", backend][..],
            &common,
        ]
        .concat(),
    );
    let want = json_of(&[&["simulate", "--backend", backend][..], controller, &common].concat());
    let envelope = field.as_object_mut().unwrap().remove("envelope").unwrap();
    assert_eq!(field, want, "{backend} {controller:?}");
    assert_eq!(envelope["fallback_green_s"], 0);
    envelope
}

#[test]
fn embedded_broker_loopback_decides_as_simulate_and_stops_on_sigterm() {
    let port = free_port();
    let listen = format!("127.0.0.1:{port}");
    let controller = [
        "--controller",
        "policy",
        "--policy",
        "../../policies/weekday-per-second",
    ];
    let (mut serve, http, _log) =
        start_serve(&[&["--mqtt-listen", listen.as_str()][..], &controller].concat());
    let broker = format!("mqtt://{listen}");
    loopback(&broker, "native", &controller, "7200");
    // a second run of the field is a new session: the same again
    loopback(&broker, "native", &controller, "3600");
    let health = get(&http, "/health");
    assert!(health.contains("\"status\":\"ok\""), "{health}");
    let metrics = get(&http, "/metrics");
    assert!(
        metrics.contains("greentime_requests_total{intersection=\"c1\"}"),
        "{metrics}"
    );
    assert!(metrics.contains("greentime_decision_latency_seconds_count"));
    let decisions = get(&http, "/intersections/c1/decisions");
    assert!(decisions.contains("\"current\":{"), "{decisions}");
    assert!(get(&http, "/intersections/nowhere").starts_with("HTTP/1.0 404"));
    // SIGTERM: finishes, flushes, exits 0
    let pid = serve.0.id() as i32;
    assert_eq!(unsafe { libc::kill(pid, libc::SIGTERM) }, 0);
    let status = serve.0.wait().unwrap();
    assert_eq!(status.code(), Some(0));
}

#[test]
fn faults_over_mqtt_are_rejected_and_serve_keeps_running() {
    let listen = format!("127.0.0.1:{}", free_port());
    let (_serve, http, log) = start_serve(&["--mqtt-listen", &listen, "--controller", "actuated"]);
    let out = Command::new(bin())
        .args([
            "field",
            "--broker",
            &format!("mqtt://{listen}"),
            "--horizon",
            "3600",
        ])
        .args([
            "--drop",
            "0.2",
            "--delay-ms",
            "1000",
            "--corrupt",
            "0.05",
            "--duplicate",
            "0.05",
        ])
        .args([
            "--reorder",
            "0.05",
            "--fail-lane",
            "E2C_1@600-1800",
            "--format",
            "json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let e = &v["envelope"];
    assert_eq!(e["greens_out_of_bounds"], 0, "{e}");
    assert!(e["rejected_messages"].as_u64().unwrap() > 0, "{e}");
    assert!(e["fallback_entries"].as_u64().unwrap() > 0, "{e}");
    assert!(e["fallback_releases"].as_u64().unwrap() > 0, "{e}");
    let lines: Vec<String> = log.try_iter().collect();
    assert!(lines.iter().any(|l| l.contains("rejected (")), "{lines:?}");
    assert!(lines.iter().any(|l| l.contains("fallback to")), "{lines:?}");
    assert!(get(&http, "/health").contains("\"status\":\"ok\""));
}

/// Mosquitto on 127.0.0.1:`port` with its configuration in `dir`, up.
fn mosquitto(dir: &std::path::Path, port: u16) -> Guard {
    let bin = ["/usr/sbin/mosquitto", "/usr/bin/mosquitto"]
        .into_iter()
        .find(|p| std::path::Path::new(p).exists())
        .expect("mosquitto (scripts/setup.sh installs it)");
    let conf = dir.join("mosquitto.conf");
    // Nagle's algorithm off: the decisions are small messages answered one by one
    std::fs::write(
        &conf,
        format!("listener {port} 127.0.0.1\nallow_anonymous true\nset_tcp_nodelay true\n"),
    )
    .unwrap();
    let guard = Guard(
        Command::new(bin)
            .arg("-c")
            .arg(&conf)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let addr = format!("127.0.0.1:{port}");
    for _ in 0..100 {
        if TcpStream::connect(&addr).is_ok() {
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    guard
}

#[test]
fn mosquitto_as_the_external_broker() {
    let dir = tempfile::tempdir().unwrap();
    let port = free_port();
    let _broker = mosquitto(dir.path(), port);
    let broker = format!("mqtt://127.0.0.1:{port}");
    let controller = ["--controller", "gap-actuated"];
    let (_serve, _http, _log) =
        start_serve(&[&["--broker", broker.as_str()][..], &controller].concat());
    loopback(&broker, "native", &controller, "3600");
}

#[test]
fn a_lost_broker_is_reconnected() {
    let dir = tempfile::tempdir().unwrap();
    let port = free_port();
    let broker = format!("mqtt://127.0.0.1:{port}");
    let first = mosquitto(dir.path(), port);
    let controller = ["--controller", "actuated"];
    let (_serve, http, log) =
        start_serve(&[&["--broker", broker.as_str()][..], &controller].concat());
    drop(first);
    loop {
        let line = log
            .recv_timeout(Duration::from_secs(20))
            .expect("serve noticed the loss");
        if line.starts_with("mqtt: lost") {
            break;
        }
    }
    assert!(get(&http, "/health").contains("\"broker_connected\":false"));
    let _second = mosquitto(dir.path(), port);
    loop {
        let line = log
            .recv_timeout(Duration::from_secs(20))
            .expect("serve reconnected");
        if line.starts_with("mqtt: subscribed") {
            break;
        }
    }
    assert!(get(&http, "/health").contains("\"broker_connected\":true"));
    loopback(&broker, "native", &controller, "1800");
}

#[test]
fn sumo_backend_loopback_decides_as_simulate() {
    let listen = format!("127.0.0.1:{}", free_port());
    let controller = ["--controller", "actuated"];
    let (_serve, _http, _log) =
        start_serve(&[&["--mqtt-listen", listen.as_str()][..], &controller].concat());
    loopback(&format!("mqtt://{listen}"), "sumo", &controller, "1800");
}

#[test]
fn many_intersections_from_a_config_file() {
    let listen = format!("127.0.0.1:{}", free_port());
    let (_serve, http, _log) = start_serve(&[
        "--mqtt-listen",
        &listen,
        "--config",
        "../../scenarios/intersections.toml",
    ]);
    let status = get(&http, "/status");
    assert!(status.contains("\"id\":\"ring-2-east\""), "{status}");
    assert!(
        status.contains("\"controller\":\"gap-actuated\""),
        "{status}"
    );
    let broker = format!("mqtt://{listen}");
    let want = json_of(&[
        "simulate",
        "--controller",
        "gap-actuated",
        "--max-gap",
        "2.5",
        "--horizon",
        "1800",
        "--seed",
        "1",
        "--format",
        "json",
    ]);
    let mut got = json_of(&[
        "field",
        "--broker",
        &broker,
        "--id",
        "ring-2-west",
        "--horizon",
        "1800",
        "--seed",
        "1",
        "--format",
        "json",
    ]);
    got.as_object_mut().unwrap().remove("envelope");
    assert_eq!(got, want);
}

#[test]
fn serve_refuses_what_it_cannot_run() {
    for (args, want) in [
        (&["--controller", "lookahead"][..], "simulated twin"),
        (&["--broker", "http://x:1"][..], "only mqtt://"),
        (&["--config", "/no/such.toml"][..], "/no/such.toml"),
        (&["--id", "a/b"][..], "no `/`"),
    ] {
        let out = Command::new(bin())
            .arg("serve")
            .args(args)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(want), "{args:?}: {err}");
    }
}
