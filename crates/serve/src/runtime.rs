//! Many intersections behind one transport: messages dispatched by topic, decision latencies
//! measured, and the state shown as JSON (the HTTP API) and Prometheus text (`/metrics`).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::time::{Duration, Instant};

use serde_json::{Value, json};

use crate::intersection::{Handled, Intersection};
use crate::reject::Reject;
use crate::schema::{Mode, id_of_field_topic};

/// Upper bounds of the decision-latency histogram's buckets, µs.
const LATENCY_BUCKETS_US: [u64; 12] = [
    50, 100, 250, 500, 1_000, 2_000, 5_000, 10_000, 25_000, 50_000, 100_000, 1_000_000,
];

/// A histogram of decision latencies.
#[derive(Debug, Clone, Default)]
pub struct Latency {
    counts: [u64; LATENCY_BUCKETS_US.len() + 1],
    sum_us: u64,
    n: u64,
}

impl Latency {
    /// Counts one latency.
    pub fn record(&mut self, d: Duration) {
        let us = d.as_micros() as u64;
        let i = LATENCY_BUCKETS_US.partition_point(|&b| b < us);
        self.counts[i] += 1;
        self.sum_us += us;
        self.n += 1;
    }

    /// Latencies counted.
    pub fn count(&self) -> u64 {
        self.n
    }
}

/// The intersections of one `serve` process.
pub struct Runtime {
    intersections: BTreeMap<String, Intersection>,
    unknown: u64,
    latency: Latency,
    started: Instant,
}

impl Runtime {
    /// A runtime of these intersections (by their ids).
    pub fn new(intersections: Vec<Intersection>) -> Runtime {
        Runtime {
            intersections: intersections
                .into_iter()
                .map(|x| (x.id().to_string(), x))
                .collect(),
            unknown: 0,
            latency: Latency::default(),
            started: Instant::now(),
        }
    }

    /// How many intersections it runs.
    pub fn len(&self) -> usize {
        self.intersections.len()
    }

    /// Whether it runs none.
    pub fn is_empty(&self) -> bool {
        self.intersections.is_empty()
    }

    /// One intersection.
    pub fn get(&self, id: &str) -> Option<&Intersection> {
        self.intersections.get(id)
    }

    /// Handles a message of `topic`; a topic of no configured intersection is rejected.
    pub fn on_message(&mut self, topic: &str, payload: &[u8]) -> Handled {
        let t0 = Instant::now();
        let Some(x) = id_of_field_topic(topic).and_then(|id| self.intersections.get_mut(id)) else {
            self.unknown += 1;
            let e = Reject::UnknownIntersection(topic.to_string());
            return Handled {
                command: None,
                log: vec![format!("rejected ({}): {e}", e.kind())],
            };
        };
        let h = x.on_payload(payload);
        if h.command.is_some() {
            self.latency.record(t0.elapsed());
        }
        h
    }

    /// The decision latencies so far.
    pub fn latency(&self) -> &Latency {
        &self.latency
    }

    /// One intersection's state as JSON (`/intersections/{id}`).
    pub fn intersection_json(&self, id: &str, with_commands: bool) -> Option<Value> {
        let x = self.intersections.get(id)?;
        let last = x.recent_commands().last();
        let mut v = json!({
            "id": id,
            "controller": x.controller_name(),
            "mode": x.mode(),
            "clock_s": x.clock_s(),
            "last_command": last,
            "stats": x.stats(),
        });
        if with_commands {
            v["recent_commands"] = json!(x.recent_commands().collect::<Vec<_>>());
        }
        Some(v)
    }

    /// Every intersection's state (`/status`).
    pub fn status_json(&self) -> Value {
        let xs: Vec<Value> = self
            .intersections
            .keys()
            .filter_map(|id| self.intersection_json(id, false))
            .collect();
        json!({
            "uptime_s": self.started.elapsed().as_secs_f64(),
            "intersections": xs,
            "unknown_topic_messages": self.unknown,
        })
    }

    /// The metrics in Prometheus' text format.
    pub fn metrics_text(&self, broker_connected: bool) -> String {
        let mut o = String::new();
        let _ = writeln!(
            o,
            "# HELP greentime_up 1 while serve runs.\n# TYPE greentime_up gauge\ngreentime_up 1"
        );
        let _ = writeln!(
            o,
            "# HELP greentime_broker_connected 1 while connected to the MQTT broker.\n# TYPE greentime_broker_connected gauge\ngreentime_broker_connected {}",
            u8::from(broker_connected)
        );
        let counters: [(&str, &str); 9] = [
            (
                "greentime_readings_total",
                "Readings accepted (whole or in part).",
            ),
            (
                "greentime_readings_missing_total",
                "Readings never received (sequence gaps).",
            ),
            ("greentime_requests_total", "Decision requests answered."),
            ("greentime_commands_total", "Commands sent, by mode."),
            (
                "greentime_rejected_total",
                "Messages or lane values rejected, by reason.",
            ),
            (
                "greentime_fallback_entries_total",
                "Switches from the primary controller to a fallback.",
            ),
            (
                "greentime_fallback_releases_total",
                "Returns to the primary controller.",
            ),
            (
                "greentime_green_seconds_total",
                "Green seconds decided, by mode.",
            ),
            (
                "greentime_controller_errors_total",
                "Panics and non-finite answers of the primary controller.",
            ),
        ];
        for (name, help) in counters {
            let _ = writeln!(o, "# HELP {name} {help}\n# TYPE {name} counter");
            for (id, x) in &self.intersections {
                let s = x.stats();
                let one = |v: u64| format!("{name}{{intersection=\"{id}\"}} {v}\n");
                let line = match name {
                    "greentime_readings_total" => one(s.readings),
                    "greentime_readings_missing_total" => one(s.readings_missing),
                    "greentime_requests_total" => one(s.requests),
                    "greentime_fallback_entries_total" => one(s.fallback_entries),
                    "greentime_fallback_releases_total" => one(s.fallback_releases),
                    "greentime_controller_errors_total" => one(s.controller_errors),
                    "greentime_commands_total" | "greentime_green_seconds_total" => {
                        let map = if name == "greentime_commands_total" {
                            &s.commands
                        } else {
                            &s.green_s
                        };
                        [Mode::Primary, Mode::Gap, Mode::Fixed]
                            .iter()
                            .map(|m| {
                                format!(
                                    "{name}{{intersection=\"{id}\",mode=\"{}\"}} {}\n",
                                    m.as_str(),
                                    map.get(m).copied().unwrap_or(0)
                                )
                            })
                            .collect()
                    }
                    _ => s
                        .rejected
                        .iter()
                        .map(|(r, n)| {
                            format!("{name}{{intersection=\"{id}\",reason=\"{r}\"}} {n}\n")
                        })
                        .collect(),
                };
                o.push_str(&line);
            }
        }
        let _ = writeln!(
            o,
            "# HELP greentime_unknown_topic_total Messages on topics of no configured intersection.\n# TYPE greentime_unknown_topic_total counter\ngreentime_unknown_topic_total {}",
            self.unknown
        );
        let name = "greentime_decision_latency_seconds";
        let _ = writeln!(
            o,
            "# HELP {name} Time to answer a request, from its arrival to its command.\n# TYPE {name} histogram"
        );
        let mut cum = 0;
        for (i, b) in LATENCY_BUCKETS_US.iter().enumerate() {
            cum += self.latency.counts[i];
            let _ = writeln!(o, "{name}_bucket{{le=\"{}\"}} {cum}", *b as f64 / 1e6);
        }
        let _ = writeln!(o, "{name}_bucket{{le=\"+Inf\"}} {}", self.latency.n);
        let _ = writeln!(o, "{name}_sum {}", self.latency.sum_us as f64 / 1e6);
        let _ = writeln!(o, "{name}_count {}", self.latency.n);
        o
    }
}
