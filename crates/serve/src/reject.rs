//! Why a message, or one lane's values in it, was rejected: each kind is logged with its
//! reason and counted in the metrics under its name.

use std::fmt;

/// A rejection. Whole-message kinds drop the message; lane kinds drop that lane's values only.
#[derive(Debug, Clone, PartialEq)]
pub enum Reject {
    /// Longer than [`crate::schema::MAX_PAYLOAD_BYTES`] (its length, bytes).
    TooLarge(usize),
    /// Not UTF-8.
    NotUtf8,
    /// Not JSON (the parser's message).
    NotJson(String),
    /// JSON, but not an object.
    NotObject,
    /// No `v`, or a version this build does not read.
    Version(Option<String>),
    /// The payload's `id` is not the topic's.
    IdMismatch(String),
    /// A `type` other than `reading` or `request`.
    UnknownType(String),
    /// A field missing, unknown or of the wrong type (the parser's message).
    BadField(String),
    /// The topic names no configured intersection (or is not a field topic).
    UnknownIntersection(String),
    /// A sequence number already received.
    Duplicate(u64),
    /// A sequence number (or time) older than one already received.
    OutOfOrder {
        /// The message's sequence number.
        seq: u64,
        /// The newest received.
        newest: u64,
    },
    /// Measured more than the maximum age before the intersection's clock.
    Stale {
        /// Its age, s.
        age_s: u32,
    },
    /// Timestamped further ahead of the intersection's clock than any clock drift explains.
    FromFuture {
        /// How far ahead, s.
        ahead_s: u32,
    },
    /// A reading without lanes.
    Empty,
    /// A lane that is not one of the intersection's.
    UnknownLane(String),
    /// The same lane twice in one reading.
    DuplicateLane(String),
    /// A value that is NaN or infinite (lane, field).
    NonFinite(String, &'static str),
    /// A negative value (lane, field).
    Negative(String, &'static str),
    /// A count that is not a whole number (lane, field).
    Fractional(String, &'static str),
    /// A value beyond what the lane can hold (lane, field, value).
    OutOfRange(String, &'static str, f64),
    /// More halting vehicles than vehicles on the lane.
    Inconsistent(String),
    /// The crossed counter went back.
    CounterBackwards(String),
    /// A request for a phase the plan does not have.
    UnknownPhase(usize),
    /// A request for a green elapsed beyond the phase's maximum.
    ElapsedBeyondMax(u32),
}

impl Reject {
    /// The kind's name, as counted in the metrics (`greentime_rejected_total{reason=...}`).
    pub fn kind(&self) -> &'static str {
        match self {
            Reject::TooLarge(_) => "too_large",
            Reject::NotUtf8 => "not_utf8",
            Reject::NotJson(_) => "not_json",
            Reject::NotObject => "not_object",
            Reject::Version(_) => "version",
            Reject::IdMismatch(_) => "id_mismatch",
            Reject::UnknownType(_) => "unknown_type",
            Reject::BadField(_) => "bad_field",
            Reject::UnknownIntersection(_) => "unknown_intersection",
            Reject::Duplicate(_) => "duplicate",
            Reject::OutOfOrder { .. } => "out_of_order",
            Reject::Stale { .. } => "stale",
            Reject::FromFuture { .. } => "from_future",
            Reject::Empty => "empty",
            Reject::UnknownLane(_) => "unknown_lane",
            Reject::DuplicateLane(_) => "duplicate_lane",
            Reject::NonFinite(..) => "non_finite",
            Reject::Negative(..) => "negative",
            Reject::Fractional(..) => "fractional",
            Reject::OutOfRange(..) => "out_of_range",
            Reject::Inconsistent(_) => "inconsistent",
            Reject::CounterBackwards(_) => "counter_backwards",
            Reject::UnknownPhase(_) => "unknown_phase",
            Reject::ElapsedBeyondMax(_) => "elapsed_beyond_max",
        }
    }

    /// Every kind's name, in the metrics' order.
    pub const KINDS: [&'static str; 24] = [
        "too_large",
        "not_utf8",
        "not_json",
        "not_object",
        "version",
        "id_mismatch",
        "unknown_type",
        "bad_field",
        "unknown_intersection",
        "duplicate",
        "out_of_order",
        "stale",
        "from_future",
        "empty",
        "unknown_lane",
        "duplicate_lane",
        "non_finite",
        "negative",
        "fractional",
        "out_of_range",
        "inconsistent",
        "counter_backwards",
        "unknown_phase",
        "elapsed_beyond_max",
    ];
}

impl fmt::Display for Reject {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Reject::TooLarge(n) => write!(
                f,
                "{n} bytes, longer than {} bytes",
                crate::schema::MAX_PAYLOAD_BYTES
            ),
            Reject::NotUtf8 => f.write_str("not UTF-8"),
            Reject::NotJson(e) => write!(f, "not JSON: {e}"),
            Reject::NotObject => f.write_str("not a JSON object"),
            Reject::Version(None) => f.write_str("no schema version `v`"),
            Reject::Version(Some(v)) => write!(
                f,
                "schema version {v}; this build reads {}",
                crate::schema::SCHEMA_VERSION
            ),
            Reject::IdMismatch(id) => write!(f, "id `{id}` is not the topic's"),
            Reject::UnknownType(t) => write!(f, "type {t}; expected reading or request"),
            Reject::BadField(e) => write!(f, "bad field: {e}"),
            Reject::UnknownIntersection(t) => write!(f, "no intersection for topic `{t}`"),
            Reject::Duplicate(seq) => write!(f, "seq {seq} already received"),
            Reject::OutOfOrder { seq, newest } => {
                write!(f, "seq {seq} after seq {newest} (out of order)")
            }
            Reject::Stale { age_s } => write!(f, "measured {age_s} s ago (stale)"),
            Reject::FromFuture { ahead_s } => write!(f, "timestamped {ahead_s} s ahead"),
            Reject::Empty => f.write_str("a reading without lanes"),
            Reject::UnknownLane(l) => write!(f, "unknown lane `{l}`"),
            Reject::DuplicateLane(l) => write!(f, "lane `{l}` twice"),
            Reject::NonFinite(l, k) => write!(f, "lane `{l}`: {k} is not finite"),
            Reject::Negative(l, k) => write!(f, "lane `{l}`: {k} is negative"),
            Reject::Fractional(l, k) => write!(f, "lane `{l}`: {k} is not a whole number"),
            Reject::OutOfRange(l, k, x) => write!(f, "lane `{l}`: {k} = {x} is out of range"),
            Reject::Inconsistent(l) => {
                write!(f, "lane `{l}`: more halting vehicles than vehicles")
            }
            Reject::CounterBackwards(l) => write!(f, "lane `{l}`: crossed counter went back"),
            Reject::UnknownPhase(p) => write!(f, "phase {p} is not in the plan"),
            Reject::ElapsedBeyondMax(s) => {
                write!(f, "green elapsed {s} s is beyond the phase's maximum")
            }
        }
    }
}
