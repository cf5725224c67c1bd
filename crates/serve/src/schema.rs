//! The message schema, version 1 (`docs/serve.md`, "Messages"): what the field sends (detector
//! readings and decision requests, on one topic so that they stay in order) and what `serve`
//! answers (signal commands), as JSON.

use serde::{Deserialize, Serialize};

use crate::reject::Reject;

/// The schema version every message carries as `v`.
pub const SCHEMA_VERSION: u32 = 1;

/// The longest message accepted, bytes.
pub const MAX_PAYLOAD_BYTES: usize = 64 * 1024;

/// The prefix of every topic.
pub const TOPIC_ROOT: &str = "greentime/v1";

/// The topic the field of intersection `id` publishes readings and requests on.
pub fn field_topic(id: &str) -> String {
    format!("{TOPIC_ROOT}/{id}/field")
}

/// The topic `serve` publishes intersection `id`'s signal commands on.
pub fn signal_topic(id: &str) -> String {
    format!("{TOPIC_ROOT}/{id}/signal")
}

/// The filter `serve` subscribes with: every intersection's field topic.
pub const FIELD_FILTER: &str = "greentime/v1/+/field";

/// The intersection id of a field topic, when it is one.
pub fn id_of_field_topic(topic: &str) -> Option<&str> {
    let rest = topic.strip_prefix(TOPIC_ROOT)?.strip_prefix('/')?;
    let id = rest.strip_suffix("/field")?;
    (!id.is_empty() && !id.contains('/')).then_some(id)
}

/// A number as sensors send it: JSON numbers, or the strings `"NaN"`, `"inf"`, `"-inf"` some
/// gateways write for readings they could not take (which the envelope rejects as non-finite).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Num {
    /// A JSON number.
    Number(f64),
    /// A number written as a string.
    #[serde(with = "num_string")]
    Text(f64),
}

impl Num {
    /// The value.
    pub fn value(self) -> f64 {
        match self {
            Num::Number(x) | Num::Text(x) => x,
        }
    }
}

mod num_string {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&x.to_string())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        let s = String::deserialize(d)?;
        s.trim()
            .parse::<f64>()
            .map_err(|_| serde::de::Error::custom(format!("`{s}` is not a number")))
    }
}

/// One lane's detector values in a reading. Absent values are ones the field does not sense.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LaneValues {
    /// The lane's SUMO id.
    pub lane: String,
    /// Halting vehicles (speed < 0.1 m/s), vehicles.
    pub halting: Num,
    /// Vehicles on the lane, vehicles.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vehicles: Option<Num>,
    /// Running count of vehicles that crossed the stop line since the counter started.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub crossed: Option<Num>,
    /// Sum of the waiting times of the lane's vehicles, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub waiting_s: Option<Num>,
    /// Seconds since a vehicle was last over the upstream detector, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub since_detection_s: Option<Num>,
}

/// Detector readings of one intersection, measured at `time_s`. Unknown top-level fields are
/// ignored (later minor additions to version 1); a lane's are not.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Reading {
    /// The schema version.
    pub v: u32,
    /// The intersection's id (as in the topic).
    pub id: String,
    /// One run of the sender (e.g. its start time): a new session resets the sequence numbers
    /// and the clock the intersection keeps (a restarted field). 0 when absent.
    #[serde(default)]
    pub session: u64,
    /// The sender's sequence number of readings, +1 each reading.
    pub seq: u64,
    /// When the readings were measured, s of the controllers' clock (seconds since the start
    /// of the day the run began).
    pub time_s: u32,
    /// The controlled (incoming) lanes' values.
    pub lanes: Vec<LaneValues>,
    /// The outgoing lanes' values (`vehicles` only), for controllers that read them.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub downstream: Vec<LaneValues>,
}

/// What a request asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RequestKind {
    /// A green is about to start: how long?
    Green,
    /// The green has run what was planned and may go on: one more second?
    Extend,
}

/// The signal cabinet asks for a decision (unknown top-level fields ignored, as for readings).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Request {
    /// The schema version.
    pub v: u32,
    /// The intersection's id.
    pub id: String,
    /// One run of the cabinet, as for readings.
    #[serde(default)]
    pub session: u64,
    /// The cabinet's sequence number of requests.
    pub seq: u64,
    /// Now, s of the controllers' clock.
    pub time_s: u32,
    /// The phase about to be served (or being served, for `extend`), in the plan's order.
    pub phase: usize,
    /// What is asked.
    pub kind: RequestKind,
    /// Seconds of this green run so far (0 for `green`).
    #[serde(default)]
    pub green_elapsed_s: u32,
}

/// What the cabinet is told to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Action {
    /// Start the phase's green for `green_s`.
    Green,
    /// Hold the green one more second.
    Extend,
    /// End the green now: the phase's yellow and all-red follow, in full.
    End,
}

/// Which controller decided.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// The configured controller (learned or classical).
    Primary,
    /// Fallback: gap-actuated on the detectors still alive.
    Gap,
    /// Fallback: the fixed-time signal program.
    Fixed,
}

impl Mode {
    /// The mode's name in messages and metrics.
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Primary => "primary",
            Mode::Gap => "gap",
            Mode::Fixed => "fixed",
        }
    }
}

/// A signal command, the answer to one request.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Command {
    /// The schema version.
    pub v: u32,
    /// The intersection's id.
    pub id: String,
    /// `serve`'s sequence number of this intersection's commands.
    pub seq: u64,
    /// The request answered.
    pub request_seq: u64,
    /// The request's time, s.
    pub time_s: u32,
    /// The phase.
    pub phase: usize,
    /// What to do.
    pub action: Action,
    /// For `green`: the green's planned length, s, within the phase's [min, max]; otherwise
    /// the green's length so far (with the extension), s.
    pub green_s: u32,
    /// Which controller decided.
    pub mode: Mode,
    /// Why it is a fallback (empty for the primary controller).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub reasons: Vec<String>,
    /// The intersection's messages rejected so far in this session (whole or in part).
    #[serde(default)]
    pub rejected: u64,
}

/// A message from the field.
#[derive(Debug, Clone, PartialEq)]
pub enum Uplink {
    /// Detector readings.
    Reading(Reading),
    /// A decision request.
    Request(Request),
}

/// A message on its way to the field topic: as sent, or as bytes (a corrupted one).
#[derive(Debug, Clone, PartialEq)]
pub enum Outgoing {
    /// A well-formed message, serialized only by a transport that needs bytes.
    Message(Uplink),
    /// Raw bytes.
    Bytes(Vec<u8>),
}

impl Outgoing {
    /// The payload.
    pub fn into_bytes(self) -> Vec<u8> {
        match self {
            Outgoing::Message(m) => m.to_json(),
            Outgoing::Bytes(b) => b,
        }
    }
}

impl Uplink {
    /// The message as JSON.
    pub fn to_json(&self) -> Vec<u8> {
        let (kind, value) = match self {
            Uplink::Reading(r) => ("reading", serde_json::to_value(r)),
            Uplink::Request(r) => ("request", serde_json::to_value(r)),
        };
        let mut value = value.expect("the schema's types serialize");
        value["type"] = kind.into();
        serde_json::to_vec(&value).expect("a JSON value serializes")
    }

    /// Parses a message of the field topic of `topic_id`: whole-message checks only (size,
    /// JSON, version, type, id, fields); the intersection checks the values.
    pub fn parse(payload: &[u8], topic_id: &str) -> Result<Uplink, Reject> {
        if payload.len() > MAX_PAYLOAD_BYTES {
            return Err(Reject::TooLarge(payload.len()));
        }
        let text = std::str::from_utf8(payload).map_err(|_| Reject::NotUtf8)?;
        // the header first (the other fields skipped, unallocated), then the message itself
        if !text.trim_start().starts_with('{') {
            return Err(match serde_json::from_str::<serde::de::IgnoredAny>(text) {
                Ok(_) => Reject::NotObject,
                Err(e) => Reject::NotJson(e.to_string()),
            });
        }
        let header: Header =
            serde_json::from_str(text).map_err(|e| Reject::NotJson(e.to_string()))?;
        match &header.v {
            None => return Err(Reject::Version(None)),
            Some(v) if v.as_u64() != Some(u64::from(SCHEMA_VERSION)) => {
                return Err(Reject::Version(Some(v.to_string())));
            }
            Some(_) => {}
        }
        if let Some(id) = header.id.as_ref().and_then(|v| v.as_str())
            && id != topic_id
        {
            return Err(Reject::IdMismatch(id.to_string()));
        }
        let bad = |e: serde_json::Error| Reject::BadField(e.to_string());
        match header.kind.as_ref().and_then(|k| k.as_str()) {
            Some("reading") => Ok(Uplink::Reading(serde_json::from_str(text).map_err(bad)?)),
            Some("request") => Ok(Uplink::Request(serde_json::from_str(text).map_err(bad)?)),
            _ => Err(Reject::UnknownType(
                header.kind.map(|k| k.to_string()).unwrap_or_default(),
            )),
        }
    }
}

/// The fields every message is checked for before it is parsed whole.
#[derive(Deserialize)]
struct Header {
    #[serde(default)]
    v: Option<serde_json::Value>,
    #[serde(default)]
    id: Option<serde_json::Value>,
    #[serde(default, rename = "type")]
    kind: Option<serde_json::Value>,
}

impl Command {
    /// The command as JSON.
    pub fn to_json(&self) -> Vec<u8> {
        let mut value = serde_json::to_value(self).expect("the schema's types serialize");
        value["type"] = "command".into();
        serde_json::to_vec(&value).expect("a JSON value serializes")
    }

    /// Parses a command (the field's side).
    pub fn parse(payload: &[u8]) -> Result<Command, String> {
        let mut value: serde_json::Value =
            serde_json::from_slice(payload).map_err(|e| e.to_string())?;
        if let Some(obj) = value.as_object_mut() {
            obj.remove("type");
        }
        serde_json::from_value(value).map_err(|e| e.to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn topics_round_trip() {
        assert_eq!(id_of_field_topic(&field_topic("x1")), Some("x1"));
        assert_eq!(id_of_field_topic("greentime/v1/a/b/field"), None);
        assert_eq!(id_of_field_topic("greentime/v1/x/signal"), None);
    }

    #[test]
    fn a_reading_round_trips_exactly() {
        let r = Reading {
            v: 1,
            id: "c".into(),
            session: 1,
            seq: 7,
            time_s: 3600,
            lanes: vec![LaneValues {
                lane: "E2C_0".into(),
                halting: Num::Number(3.0),
                vehicles: Some(Num::Number(5.0)),
                crossed: Some(Num::Number(120.0)),
                waiting_s: Some(Num::Number(0.1 + 0.2)),
                since_detection_s: Some(Num::Number(1.0 / 3.0)),
            }],
            downstream: vec![],
        };
        let json = Uplink::Reading(r.clone()).to_json();
        assert_eq!(Uplink::parse(&json, "c"), Ok(Uplink::Reading(r)));
    }

    #[test]
    fn nan_strings_parse_as_numbers() {
        let j = br#"{"v":1,"type":"reading","id":"c","seq":0,"time_s":0,"lanes":[{"lane":"a","halting":"NaN"}]}"#;
        let Ok(Uplink::Reading(r)) = Uplink::parse(j, "c") else {
            panic!("not parsed")
        };
        assert!(r.lanes[0].halting.value().is_nan());
    }
}
