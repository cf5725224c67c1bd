//! Every kind of bad message is rejected with its reason, logged and counted, and the runtime
//! goes on answering; a controller that panics or answers NaN never takes it down.

use greentime_control::{Actuated, Controller, Decision};
use greentime_scenario::Scenario;
use greentime_serve::runtime::Runtime;
use greentime_serve::schema::{Action, Mode, field_topic};
use greentime_serve::{EnvelopeConfig, Intersection};
use serde_json::{Value, json};

fn scenario() -> Scenario {
    Scenario::default_scenario()
}

fn lanes(s: &Scenario, halting: u32) -> Vec<Value> {
    s.controlled_lane_ids()
        .iter()
        .map(|l| {
            json!({"lane": l, "halting": halting, "vehicles": halting + 2, "crossed": 10,
                        "waiting_s": 4.0, "since_detection_s": 1.0})
        })
        .collect()
}

fn reading(s: &Scenario, seq: u64, time_s: u32) -> Value {
    json!({"v": 1, "type": "reading", "id": "c1", "seq": seq, "time_s": time_s, "lanes": lanes(s, 3)})
}

fn request(seq: u64, time_s: u32, phase: usize) -> Value {
    json!({"v": 1, "type": "request", "id": "c1", "seq": seq, "time_s": time_s, "phase": phase,
           "kind": "green", "green_elapsed_s": 0})
}

fn runtime(c: Box<dyn Controller + Send>) -> Runtime {
    let s = scenario();
    Runtime::new(vec![Intersection::new(
        "c1",
        &s,
        c,
        EnvelopeConfig::default(),
    )])
}

fn send(rt: &mut Runtime, v: &Value) -> greentime_serve::Handled {
    rt.on_message(&field_topic("c1"), &serde_json::to_vec(v).unwrap())
}

/// A runtime that has taken readings at 0..=10 s and answered a request at 10 s.
fn primed() -> Runtime {
    let s = scenario();
    let mut rt = runtime(Box::new(Actuated {
        threshold_veh: 50.0,
    }));
    for t in 0..=10 {
        assert!(send(&mut rt, &reading(&s, u64::from(t), t)).log.is_empty());
    }
    let h = send(&mut rt, &request(0, 10, 0));
    assert_eq!(h.command.unwrap().mode, Mode::Primary);
    rt
}

/// Sends `payload` to a primed runtime: it is rejected as `kind`, logged with it, counted,
/// and a good reading and request after it are still answered by the primary controller.
fn rejects(kind: &str, topic: Option<&str>, payload: &[u8]) {
    let s = scenario();
    let mut rt = primed();
    let h = rt.on_message(topic.unwrap_or(&field_topic("c1")), payload);
    assert!(h.command.is_none(), "{kind}");
    assert!(
        h.log
            .iter()
            .any(|l| l.contains(&format!("rejected ({kind})"))),
        "{kind}: {:?}",
        h.log
    );
    let x = rt.get("c1").unwrap();
    if kind != "unknown_intersection" {
        assert_eq!(
            x.stats().rejected.get(kind),
            Some(&1),
            "{kind}: {:?}",
            x.stats().rejected
        );
    }
    assert!(send(&mut rt, &reading(&s, 12, 11)).log.is_empty(), "{kind}");
    let c = send(&mut rt, &request(1, 11, 1)).command.expect(kind);
    assert_eq!((c.action, c.mode), (Action::Green, Mode::Primary), "{kind}");
}

fn with(mut v: Value, f: impl FnOnce(&mut Value)) -> Vec<u8> {
    f(&mut v);
    serde_json::to_vec(&v).unwrap()
}

#[test]
fn every_kind_of_bad_message_is_rejected_and_the_runtime_goes_on() {
    let s = scenario();
    let good = || reading(&s, 11, 10);
    let cases: Vec<(&str, Option<&str>, Vec<u8>)> = vec![
        ("too_large", None, vec![b' '; 70_000]),
        ("not_utf8", None, vec![b'{', 0xff, b'}']),
        ("not_json", None, b"{\"v\":1,".to_vec()),
        ("not_object", None, b"[1,2,3]".to_vec()),
        ("version", None, with(good(), |v| v["v"] = 2.into())),
        ("id_mismatch", None, with(good(), |v| v["id"] = "c9".into())),
        (
            "unknown_type",
            None,
            with(good(), |v| v["type"] = "status".into()),
        ),
        (
            "bad_field",
            None,
            with(good(), |v| v["seq"] = "eleven".into()),
        ),
        (
            "unknown_intersection",
            Some("greentime/v1/nowhere/field"),
            with(good(), |_| {}),
        ),
        ("duplicate", None, with(reading(&s, 10, 10), |_| {})),
        ("out_of_order", None, with(reading(&s, 12, 9), |_| {})),
        ("from_future", None, with(reading(&s, 11, 5000), |_| {})),
        ("empty", None, with(good(), |v| v["lanes"] = json!([]))),
        (
            "unknown_lane",
            None,
            with(good(), |v| v["lanes"][0]["lane"] = "X_0".into()),
        ),
        (
            "duplicate_lane",
            None,
            with(good(), |v| {
                let l = v["lanes"][0].clone();
                v["lanes"].as_array_mut().unwrap().push(l);
            }),
        ),
        (
            "non_finite",
            None,
            with(good(), |v| v["lanes"][0]["waiting_s"] = "NaN".into()),
        ),
        (
            "negative",
            None,
            with(good(), |v| v["lanes"][0]["halting"] = (-1).into()),
        ),
        (
            "fractional",
            None,
            with(good(), |v| v["lanes"][0]["halting"] = 2.5.into()),
        ),
        (
            "out_of_range",
            None,
            with(good(), |v| v["lanes"][0]["halting"] = 100_000.into()),
        ),
        (
            "inconsistent",
            None,
            with(good(), |v| v["lanes"][0]["vehicles"] = 1.into()),
        ),
        (
            "counter_backwards",
            None,
            with(good(), |v| v["lanes"][0]["crossed"] = 3.into()),
        ),
        ("unknown_phase", None, with(request(1, 10, 9), |_| {})),
        (
            "elapsed_beyond_max",
            None,
            with(request(1, 10, 0), |v| {
                v["kind"] = "extend".into();
                v["green_elapsed_s"] = 500.into();
            }),
        ),
    ];
    assert!(cases.len() >= 15);
    for (kind, topic, payload) in &cases {
        rejects(kind, *topic, payload);
    }
    // every kind the runtime knows is tested
    let mut tested: Vec<&str> = cases.iter().map(|c| c.0).collect();
    tested.push("stale"); // below
    // stale: measured more than --max-age before the clock a request set
    let mut rt = primed();
    send(&mut rt, &request(1, 30, 1));
    let h = send(&mut rt, &reading(&s, 11, 20));
    assert!(
        h.log.iter().any(|l| l.contains("rejected (stale)")),
        "{:?}",
        h.log
    );
    assert_eq!(
        rt.get("c1").unwrap().stats().rejected.get("stale"),
        Some(&1)
    );
    assert!(send(&mut rt, &reading(&s, 12, 30)).log.is_empty());
    assert!(send(&mut rt, &request(2, 31, 2)).command.is_some());
    for k in greentime_serve::reject::Reject::KINDS {
        assert!(tested.contains(&k), "{k} untested");
    }
}

#[test]
fn stale_and_missing_lanes_fall_back_and_release() {
    let s = scenario();
    let mut rt = primed();
    // E2C_1 stops reporting: after --max-age it is stale, gap-actuated takes over
    let mut seq = 11;
    for t in 11..=20 {
        let mut r = reading(&s, seq, t);
        r["lanes"]
            .as_array_mut()
            .unwrap()
            .retain(|l| l["lane"] != "E2C_1");
        send(&mut rt, &r);
        seq += 1;
    }
    let h = send(&mut rt, &request(1, 20, 1));
    let c = h.command.unwrap();
    assert_eq!(c.mode, Mode::Gap, "{c:?}");
    assert!(c.reasons.iter().any(|r| r.contains("stale E2C_1")), "{c:?}");
    assert!(
        h.log.iter().any(|l| l.contains("fallback to gap")),
        "{:?}",
        h.log
    );
    // every lane silent: the program
    let c = send(&mut rt, &request(2, 40, 2)).command.unwrap();
    assert_eq!(
        (c.mode, c.green_s),
        (Mode::Fixed, s.signal.phases[2].program_green_s)
    );
    // good readings again: back after the recovery time
    for t in 41..=60 {
        send(&mut rt, &reading(&s, seq, t));
        seq += 1;
    }
    let h = send(&mut rt, &request(3, 60, 3));
    assert_eq!(h.command.unwrap().mode, Mode::Primary);
    assert!(h.log.iter().any(|l| l.contains("back to the primary")));
    let st = rt.get("c1").unwrap().stats();
    assert_eq!((st.fallback_entries, st.fallback_releases), (1, 1));
}

struct Faulty {
    nan: bool,
}

impl Controller for Faulty {
    fn name(&self) -> String {
        "faulty".into()
    }
    fn green_s(&mut self, _: &Decision<'_>) -> f64 {
        if self.nan {
            f64::NAN
        } else {
            panic!("a controller bug")
        }
    }
}

#[test]
fn a_failing_controller_falls_back_and_the_runtime_survives() {
    let s = scenario();
    for nan in [false, true] {
        let mut rt = runtime(Box::new(Faulty { nan }));
        send(&mut rt, &reading(&s, 0, 0));
        let h = send(&mut rt, &request(0, 0, 0));
        let c = h.command.unwrap();
        assert_eq!(c.mode, Mode::Gap, "{c:?}");
        let p = &s.signal.phases[0];
        assert!((p.min_green_s..=p.max_green_s).contains(&c.green_s));
        assert_eq!(rt.get("c1").unwrap().stats().controller_errors, 1);
        assert!(
            h.log.iter().any(|l| l.contains("controller `faulty`")),
            "{:?}",
            h.log
        );
    }
}

#[test]
fn greens_stay_within_bounds_whatever_the_controller_says() {
    struct Wild(f64);
    impl Controller for Wild {
        fn name(&self) -> String {
            "wild".into()
        }
        fn green_s(&mut self, _: &Decision<'_>) -> f64 {
            self.0
        }
    }
    let s = scenario();
    for (g, phase) in [(1e9, 0), (-50.0, 1), (0.0, 2)] {
        let mut rt = runtime(Box::new(Wild(g)));
        send(&mut rt, &reading(&s, 0, 0));
        let c = send(&mut rt, &request(0, 0, phase)).command.unwrap();
        let p = &s.signal.phases[phase];
        assert!(
            (p.min_green_s..=p.max_green_s).contains(&c.green_s),
            "{g}: {c:?}"
        );
    }
}

#[test]
fn a_new_session_restarts_sequence_numbers_clock_and_counts() {
    let s = scenario();
    let mut rt = primed();
    // a rejection in the first session
    send(&mut rt, &reading(&s, 3, 3));
    let c = send(&mut rt, &request(1, 11, 1)).command.unwrap();
    assert_eq!(c.rejected, 1);
    // the field restarts: session 7, sequence numbers and time from 0 again
    let mut r = reading(&s, 0, 0);
    r["session"] = 7.into();
    let h = send(&mut rt, &r);
    assert!(
        h.log.iter().any(|l| l.contains("new session 7")),
        "{:?}",
        h.log
    );
    let mut q = request(0, 0, 0);
    q["session"] = 7.into();
    let c = send(&mut rt, &q).command.unwrap();
    assert_eq!((c.mode, c.rejected), (Mode::Primary, 0), "{c:?}");
}
