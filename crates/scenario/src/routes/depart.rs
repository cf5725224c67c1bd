//! A vehicle's departure attributes (`departLane`, `departPos`, `departSpeed`) as SUMO 1.28
//! reads them, with its defaults (`best_prob`, `base`, `avg`).

use std::fmt;

/// `departLane`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DepartLane {
    /// A lane index.
    Index(usize),
    /// Uniformly among the lanes that allow the vehicle's class.
    Random,
    /// The allowed lane with the most room ahead of the insertion point.
    Free,
    /// `free` among the lanes that lead to the route's next edge.
    Allowed,
    /// `free` among the lanes with the longest continuation along the route.
    Best,
    /// As `best`, but never left of a faster last vehicle (SUMO 1.28's default).
    BestProb,
    /// The first (rightmost) lane that allows the class.
    First,
}

/// `departPos`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DepartPos {
    /// Front at this position, m (negative: from the lane's end).
    At(f64),
    /// Uniform on the lane.
    Random,
    /// The first free place from the lane's start.
    Free,
    /// Front at the vehicle's length + 0.1 m (SUMO's default).
    Base,
    /// As far downstream as the last vehicle allows.
    Last,
    /// Up to ten random positions, then `free` (SUMO's `random_free`).
    RandomFree,
    /// At the end of the vehicle's first stop (SUMO's `stop`).
    Stop,
}

/// `departSpeed`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DepartSpeed {
    /// This speed, m/s (never lowered: the vehicle waits until it is safe).
    At(f64),
    /// Uniform in [0, the vehicle's lane limit), lowered to the safe speed.
    Random,
    /// The vehicle's lane limit, lowered to the safe speed.
    Max,
    /// The vehicle's lane limit, never lowered.
    Desired,
    /// The lane's speed limit, never lowered.
    SpeedLimit,
    /// The last vehicle's speed on the lane (the lane limit when empty).
    Last,
    /// The mean speed on the lane (the lane limit when empty; SUMO 1.28's default).
    Avg,
}

impl DepartLane {
    /// Parses a `departLane` value.
    pub fn parse(s: &str) -> Option<DepartLane> {
        Some(match s.trim() {
            "random" => DepartLane::Random,
            "free" => DepartLane::Free,
            "allowed" => DepartLane::Allowed,
            "best" => DepartLane::Best,
            "best_prob" | "default" => DepartLane::BestProb,
            "first" => DepartLane::First,
            n => DepartLane::Index(n.parse().ok()?),
        })
    }
}

impl DepartPos {
    /// Parses a `departPos` value.
    pub fn parse(s: &str) -> Option<DepartPos> {
        Some(match s.trim() {
            "random" => DepartPos::Random,
            "random_free" => DepartPos::RandomFree,
            "stop" => DepartPos::Stop,
            "free" => DepartPos::Free,
            "base" | "default" => DepartPos::Base,
            "last" => DepartPos::Last,
            n => DepartPos::At(n.parse().ok().filter(|x: &f64| x.is_finite())?),
        })
    }
}

impl DepartSpeed {
    /// Parses a `departSpeed` value.
    pub fn parse(s: &str) -> Option<DepartSpeed> {
        Some(match s.trim() {
            "random" => DepartSpeed::Random,
            "max" => DepartSpeed::Max,
            "desired" => DepartSpeed::Desired,
            "speedLimit" => DepartSpeed::SpeedLimit,
            "last" => DepartSpeed::Last,
            "avg" | "default" => DepartSpeed::Avg,
            n => DepartSpeed::At(
                n.parse()
                    .ok()
                    .filter(|x: &f64| x.is_finite() && *x >= 0.0)?,
            ),
        })
    }
}

impl fmt::Display for DepartLane {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DepartLane::Index(i) => write!(f, "{i}"),
            DepartLane::Random => f.write_str("random"),
            DepartLane::Free => f.write_str("free"),
            DepartLane::Allowed => f.write_str("allowed"),
            DepartLane::Best => f.write_str("best"),
            DepartLane::BestProb => f.write_str("best_prob"),
            DepartLane::First => f.write_str("first"),
        }
    }
}

impl fmt::Display for DepartPos {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DepartPos::At(x) => write!(f, "{x}"),
            DepartPos::Random => f.write_str("random"),
            DepartPos::Free => f.write_str("free"),
            DepartPos::Base => f.write_str("base"),
            DepartPos::Last => f.write_str("last"),
            DepartPos::RandomFree => f.write_str("random_free"),
            DepartPos::Stop => f.write_str("stop"),
        }
    }
}

impl fmt::Display for DepartSpeed {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DepartSpeed::At(x) => write!(f, "{x}"),
            DepartSpeed::Random => f.write_str("random"),
            DepartSpeed::Max => f.write_str("max"),
            DepartSpeed::Desired => f.write_str("desired"),
            DepartSpeed::SpeedLimit => f.write_str("speedLimit"),
            DepartSpeed::Last => f.write_str("last"),
            DepartSpeed::Avg => f.write_str("avg"),
        }
    }
}
