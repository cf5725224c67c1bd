//! The scale bench: one `serve` runtime, many intersections, one reading and one request per
//! intersection per second, spread evenly over each second, through the embedded broker's
//! router (in-process links, so TCP is not what is measured). The latency of a decision is from
//! the request's publication to its command's arrival.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::Result;
use greentime_control::Controller;
use greentime_scenario::Scenario;
use serde::Serialize;
use serde_json::json;

use crate::mqtt::{Shared, serve_local, start_embedded_broker_with};
use crate::runtime::Runtime;
use crate::schema::{Command, field_topic};
use crate::{EnvelopeConfig, Intersection};

/// What the bench measured.
#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    /// Intersections served.
    pub intersections: usize,
    /// Seconds of load.
    pub seconds: u32,
    /// The primary controller.
    pub controller: String,
    /// Requests sent (one per intersection per second).
    pub requests: u64,
    /// Requests answered.
    pub answered: u64,
    /// Messages per second into `serve` (readings and requests).
    pub messages_per_s: f64,
    /// Decision latency percentiles, ms.
    pub p50_ms: f64,
    /// 99th percentile, ms.
    pub p99_ms: f64,
    /// 99.9th percentile, ms.
    pub p999_ms: f64,
    /// The longest, ms.
    pub max_ms: f64,
    /// The process's resident memory at the end, MiB (broker, runtime and load generator).
    pub rss_mib: f64,
    /// Its peak, MiB.
    pub peak_rss_mib: f64,
}

fn status_mib(key: &str) -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with(key))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kib| kib / 1024.0)
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() as f64 - 1.0) * q).round() as usize]
}

/// Runs `n` intersections of `scenario`, each deciding with a controller from `make`, under
/// `seconds` of load.
pub fn bench_serve(
    scenario: &Scenario,
    make: &dyn Fn() -> Result<Box<dyn Controller + Send>>,
    n: usize,
    seconds: u32,
) -> Result<BenchReport> {
    let mut xs = Vec::with_capacity(n);
    for i in 0..n {
        xs.push(Intersection::new(
            &format!("b{i}"),
            scenario,
            make()?,
            EnvelopeConfig::default(),
        ));
    }
    let controller = xs
        .first()
        .map(|x| x.controller_name().to_string())
        .unwrap_or_default();
    let shared = Arc::new(Shared {
        runtime: Mutex::new(Runtime::new(xs)),
        connected: AtomicBool::new(false),
    });
    let addr = crate::mqtt::free_addr("127.0.0.1")?;
    let mut links = start_embedded_broker_with(addr, &["greentime-serve", "greentime-bench"])?;
    let mut load = links.pop().expect("two links");
    let serve_link = links.pop().expect("two links");
    let stop = Arc::new(AtomicBool::new(false));
    let quiet: crate::mqtt::Log = Arc::new(|_| {});
    let server = {
        let (s, st) = (shared.clone(), stop.clone());
        std::thread::spawn(move || serve_local(&s, serve_link, &st, &quiet))
    };
    while !shared.connected.load(Ordering::SeqCst) {
        std::thread::sleep(Duration::from_millis(10));
    }
    load.tx
        .subscribe("greentime/v1/+/signal")
        .map_err(|e| anyhow::anyhow!("subscribing: {e}"))?;
    std::thread::sleep(Duration::from_millis(200));
    let total = n * seconds as usize;
    let sent: Arc<Mutex<Vec<Option<Instant>>>> = Arc::new(Mutex::new(vec![None; total]));
    let mut rx = load.rx;
    let receiver = {
        let sent = sent.clone();
        let stop = stop.clone();
        std::thread::spawn(move || {
            let mut lat = Vec::with_capacity(total);
            while !stop.load(Ordering::SeqCst) && lat.len() < total {
                let f = match rx.recv_deadline(Instant::now() + Duration::from_millis(100)) {
                    Ok(Some(rumqttd::Notification::Forward(f))) => f,
                    // paused by the router: ask for more (see `serve_local`)
                    Ok(Some(rumqttd::Notification::Unschedule)) => {
                        let _ = rx.ready();
                        continue;
                    }
                    _ => continue,
                };
                let now = Instant::now();
                let Ok(c) = Command::parse(&f.publish.payload) else {
                    continue;
                };
                let i: usize = c.id[1..].parse().unwrap_or(0);
                let k = c.request_seq as usize * n + i;
                if let Some(t) = sent.lock().expect("no panic").get(k).copied().flatten() {
                    lat.push(now.duration_since(t).as_secs_f64() * 1e3);
                }
            }
            lat
        })
    };
    let lanes: Vec<String> = scenario
        .controlled_lane_ids()
        .into_iter()
        .map(String::from)
        .collect();
    let phases = scenario.signal.phases.len();
    let start = Instant::now();
    let mut tx = load.tx;
    for s in 0..seconds {
        for i in 0..n {
            // spread evenly over the second
            let due = start
                + Duration::from_secs(u64::from(s))
                + Duration::from_secs_f64(i as f64 / n as f64);
            if let Some(wait) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
            let id = format!("b{i}");
            let values: Vec<_> = lanes
                .iter()
                .enumerate()
                .map(|(l, lane)| {
                    let h = (s as usize * 7 + i * 3 + l) % 9;
                    json!({"lane": lane, "halting": h, "vehicles": h + 2, "crossed": s,
                           "waiting_s": (h * 4) as f64, "since_detection_s": (l % 5) as f64})
                })
                .collect();
            let reading = json!({"v": 1, "type": "reading", "id": id, "seq": s, "time_s": s,
                                 "lanes": values});
            let phase = (s as usize / 2) % phases;
            let (kind, elapsed) = if s % 2 == 0 {
                ("green", 0)
            } else {
                ("extend", scenario.signal.phases[phase].min_green_s)
            };
            let request = json!({"v": 1, "type": "request", "id": id, "seq": s, "time_s": s,
                                 "phase": phase, "kind": kind, "green_elapsed_s": elapsed});
            let topic = field_topic(&id);
            let _ = tx.publish(topic.clone(), serde_json::to_vec(&reading)?);
            sent.lock().expect("no panic")[s as usize * n + i] = Some(Instant::now());
            let _ = tx.publish(topic, serde_json::to_vec(&request)?);
        }
    }
    let load_s = start.elapsed().as_secs_f64();
    // the last answers
    let deadline = Instant::now() + Duration::from_secs(10);
    while !receiver.is_finished() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(10));
    }
    stop.store(true, Ordering::SeqCst);
    let mut lat = receiver.join().expect("the receiver does not panic");
    server.join().expect("serve does not panic")?;
    lat.sort_by(f64::total_cmp);
    Ok(BenchReport {
        intersections: n,
        seconds,
        controller,
        requests: total as u64,
        answered: lat.len() as u64,
        messages_per_s: 2.0 * total as f64 / load_s,
        p50_ms: quantile(&lat, 0.5),
        p99_ms: quantile(&lat, 0.99),
        p999_ms: quantile(&lat, 0.999),
        max_ms: lat.last().copied().unwrap_or(f64::NAN),
        rss_mib: status_mib("VmRSS:"),
        peak_rss_mib: status_mib("VmHWM:"),
    })
}
