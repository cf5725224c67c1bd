//! Turning-movement counts: a CSV of one row per day and interval (`day,start,<movements>`),
//! checked against the scenario's movements and for whole days of equal intervals, and the
//! day profile a run's demand is built from (one day, the weekday mean, or a weekday drawn).

use std::collections::BTreeMap;
use std::fmt;
use std::str::FromStr;

use crate::error::{ScenarioError, read_text};
use crate::scenario::Scenario;

/// The default one-week counts (synthetic; see `data/README.md`).
pub const DEFAULT_COUNTS_CSV: &str = include_str!("../../../data/second-ring-road-week.csv");

/// The day counts describe, s: every day's rows run from 00:00 to 24:00, so no run is longer.
pub const DAY_S: u32 = 86_400;

/// A day of the week, Sunday first (the Gulf work week is Sunday–Thursday).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Day {
    /// Sunday.
    Sun,
    /// Monday.
    Mon,
    /// Tuesday.
    Tue,
    /// Wednesday.
    Wed,
    /// Thursday.
    Thu,
    /// Friday.
    Fri,
    /// Saturday.
    Sat,
}

impl Day {
    /// Every day, Sunday first.
    pub const ALL: [Day; 7] = [
        Day::Sun,
        Day::Mon,
        Day::Tue,
        Day::Wed,
        Day::Thu,
        Day::Fri,
        Day::Sat,
    ];
    /// The work week, Sunday to Thursday.
    pub const WEEKDAYS: [Day; 5] = [Day::Sun, Day::Mon, Day::Tue, Day::Wed, Day::Thu];

    /// The name in counts files and `--day`: `sun`, `mon`, ...
    pub fn name(self) -> &'static str {
        ["sun", "mon", "tue", "wed", "thu", "fri", "sat"][self as usize]
    }

    fn parse(s: &str) -> Option<Day> {
        Day::ALL
            .into_iter()
            .find(|d| d.name() == s.trim().to_ascii_lowercase())
    }
}

/// Which day's demand to simulate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DaySpec {
    /// One day of the week as counted.
    One(Day),
    /// The mean of Sunday–Thursday, interval by interval.
    AverageWeekday,
    /// One of Sunday–Thursday drawn per episode (for training).
    WeekdayMix,
}

impl FromStr for DaySpec {
    type Err = ScenarioError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "weekday" => Ok(DaySpec::AverageWeekday),
            "weekdays" => Ok(DaySpec::WeekdayMix),
            other => Day::parse(other).map(DaySpec::One).ok_or_else(|| ScenarioError::Option {
                option: "--day".into(),
                message: format!(
                    "unknown day `{s}`; expected one of sun, mon, tue, wed, thu, fri, sat, weekday (mean of sun-thu), weekdays (one drawn per episode)"
                ),
            }),
        }
    }
}

impl fmt::Display for DaySpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DaySpec::One(d) => f.write_str(d.name()),
            DaySpec::AverageWeekday => f.write_str("weekday"),
            DaySpec::WeekdayMix => f.write_str("weekdays"),
        }
    }
}

/// Counts of one interval, one value per scenario movement (scenario order).
#[derive(Debug, Clone, PartialEq)]
pub struct IntervalCounts {
    /// When the interval starts, s since midnight.
    pub start_s: u32,
    /// When it ends (the next row's start, or 24:00), s since midnight.
    pub end_s: u32,
    /// Vehicles counted per movement over the interval.
    pub veh: Vec<f64>,
}

/// A day's counts, ready to become demand.
#[derive(Debug, Clone, PartialEq)]
pub struct DayProfile {
    /// The day the counts are of (`mon`, ..., or `weekday` for the mean).
    pub label: String,
    /// The day's intervals, in time order.
    pub intervals: Vec<IntervalCounts>,
}

impl DayProfile {
    /// Total vehicles counted over the day.
    pub fn total_veh(&self) -> f64 {
        self.intervals.iter().flat_map(|i| i.veh.iter()).sum()
    }
}

/// A turning-movement counts table, validated against a scenario's movements.
#[derive(Debug, Clone)]
pub struct Counts {
    /// Where the counts came from (a path, or the embedded file's name).
    pub origin: String,
    /// Movement names in scenario order (the order of every `veh` vector).
    pub movements: Vec<String>,
    /// Each counted day's intervals, in time order.
    pub days: BTreeMap<Day, Vec<IntervalCounts>>,
    /// FNV-1a of the file's text, for manifests.
    pub fingerprint: String,
}

fn parse_hhmm(s: &str) -> Option<u32> {
    let (h, m) = s.trim().split_once(':')?;
    if h.is_empty() || h.len() > 2 || m.len() != 2 {
        return None;
    }
    let (h, m): (u32, u32) = (h.parse().ok()?, m.parse().ok()?);
    (m < 60).then_some(h * 3600 + m * 60)
}

fn hhmm(s: u32) -> String {
    format!("{:02}:{:02}", s / 3600, s / 60 % 60)
}

/// Every day's rows start at 00:00 and follow each other at the file's one interval length up
/// to 24:00: a row that is missing would otherwise stretch the row before it over its time
/// (spreading that row's count thinner, losing the missing row's traffic) and a day that
/// starts late would get no traffic before its first row.
fn check_intervals(
    days: &BTreeMap<Day, Vec<IntervalCounts>>,
    lines: &BTreeMap<Day, Vec<usize>>,
    err: &dyn Fn(usize, Option<&str>, String) -> ScenarioError,
) -> Result<(), ScenarioError> {
    // the interval length: the most common gap between rows (the smallest of a tie); one row
    // a day counts the whole day
    let mut gaps: BTreeMap<u32, usize> = BTreeMap::new();
    for list in days.values() {
        for w in list.windows(2) {
            *gaps.entry(w[1].start_s - w[0].start_s).or_default() += 1;
        }
    }
    let step = gaps
        .iter()
        .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(a.0)))
        .map_or(DAY_S, |(&g, _)| g);
    let every = format!(
        "each day needs one row every {} min from 00:00 to {}",
        step / 60,
        hhmm(DAY_S.saturating_sub(step))
    );
    for (day, list) in days {
        let at = &lines[day];
        let first = &list[0];
        if first.start_s != 0 {
            return Err(err(
                at[0],
                Some("start"),
                format!(
                    "{}'s first row starts at {}, so the day would have no traffic before it; {every}",
                    day.name(),
                    hhmm(first.start_s)
                ),
            ));
        }
        for (i, w) in list.windows(2).enumerate() {
            let gap = w[1].start_s - w[0].start_s;
            if gap != step {
                let what = if gap > step {
                    format!(
                        "the {} row is missing (it would stretch the {} row over its time)",
                        hhmm(w[0].start_s + step),
                        hhmm(w[0].start_s)
                    )
                } else {
                    format!("it comes {} min after the previous row", gap / 60)
                };
                return Err(err(
                    at[i + 1],
                    Some("start"),
                    format!(
                        "{} jumps from {} to {}, but this file's rows are {} min apart: {what}; {every}",
                        day.name(),
                        hhmm(w[0].start_s),
                        hhmm(w[1].start_s),
                        step / 60
                    ),
                ));
            }
        }
        let last = list.last().expect("a day has rows");
        if last.start_s + step != DAY_S {
            return Err(err(
                *at.last().expect("a day has rows"),
                Some("start"),
                format!(
                    "{}'s last row starts at {}, but with rows {} min apart the day's last row starts at {} (rows missing at the end of the day?); {every}",
                    day.name(),
                    hhmm(last.start_s),
                    step / 60,
                    hhmm(DAY_S - step)
                ),
            ));
        }
    }
    Ok(())
}

impl Counts {
    /// The default week of counts for the default scenario's movements.
    pub fn default_counts(scenario: &Scenario) -> Counts {
        Counts::parse(
            DEFAULT_COUNTS_CSV,
            "<embedded second-ring-road-week.csv>",
            scenario,
        )
        .expect("the embedded counts are valid")
    }

    /// No counts (the demand comes from elsewhere, named by `origin`).
    pub fn none(scenario: &Scenario, origin: &str) -> Counts {
        Counts {
            origin: origin.to_string(),
            movements: scenario.movements.iter().map(|m| m.name.clone()).collect(),
            days: BTreeMap::new(),
            fingerprint: String::new(),
        }
    }

    /// Reads a counts CSV file.
    pub fn from_file(path: &std::path::Path, scenario: &Scenario) -> Result<Counts, ScenarioError> {
        let text = read_text(
            path,
            "a turning-movement counts CSV (day,start,<movements>)",
        )?;
        Counts::parse(&text, &path.display().to_string(), scenario)
    }

    /// Parses counts CSV text; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str, scenario: &Scenario) -> Result<Counts, ScenarioError> {
        let err = |line: usize, column: Option<&str>, message: String| ScenarioError::Counts {
            path: origin.to_string(),
            line,
            column: column.map(str::to_string),
            message,
        };
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .comment(Some(b'#'))
            .from_reader(text.as_bytes());
        let header = reader
            .headers()
            .map_err(|e| err(1, None, format!("cannot read the header: {e}")))?
            .clone();
        let names: Vec<&str> = header.iter().collect();
        let movements: Vec<String> = scenario.movements.iter().map(|m| m.name.clone()).collect();
        let expected = format!("day,start,{}", movements.join(","));
        let col = |name: &str| names.iter().position(|n| n.eq_ignore_ascii_case(name));
        let day_col = col("day").ok_or_else(|| {
            err(
                1,
                None,
                format!("missing column `day` in the header; expected columns {expected}"),
            )
        })?;
        let start_col = col("start").ok_or_else(|| {
            err(
                1,
                None,
                format!("missing column `start` in the header; expected columns {expected}"),
            )
        })?;
        let mut mov_cols = Vec::new();
        for m in &movements {
            mov_cols.push(col(m).ok_or_else(|| {
                err(
                    1,
                    None,
                    format!("missing column `{m}` in the header; expected columns {expected}"),
                )
            })?);
        }
        for (i, n) in names.iter().enumerate() {
            if i != day_col && i != start_col && !mov_cols.contains(&i) {
                return Err(err(
                    1,
                    Some(n),
                    format!(
                        "unknown movement `{n}`: the scenario `{}` has movements {}; rename the column or add the movement to the scenario",
                        scenario.name,
                        movements.join(", ")
                    ),
                ));
            }
        }

        let mut days: BTreeMap<Day, Vec<IntervalCounts>> = BTreeMap::new();
        // the line of each row, per day
        let mut lines: BTreeMap<Day, Vec<usize>> = BTreeMap::new();
        for rec in reader.records() {
            let rec = rec.map_err(|e| {
                let line = e.position().map(|p| p.line() as usize).unwrap_or(0);
                err(line, None, format!("malformed CSV record: {e}"))
            })?;
            let line = rec.position().map(|p| p.line() as usize).unwrap_or(0);
            let day_s = rec.get(day_col).unwrap_or("");
            let day = Day::parse(day_s).ok_or_else(|| {
                err(
                    line,
                    Some("day"),
                    format!(
                        "unknown day `{day_s}`; expected one of sun, mon, tue, wed, thu, fri, sat"
                    ),
                )
            })?;
            let start_s = rec.get(start_col).unwrap_or("");
            let start = parse_hhmm(start_s).ok_or_else(|| {
                err(
                    line,
                    Some("start"),
                    format!("`{start_s}` is not a time of day; expected HH:MM"),
                )
            })?;
            if start >= DAY_S {
                return Err(err(
                    line,
                    Some("start"),
                    format!("`{start_s}` is past 24:00; intervals must start before 24:00"),
                ));
            }
            let mut veh = Vec::with_capacity(movements.len());
            for (m, &c) in movements.iter().zip(&mov_cols) {
                let raw = rec.get(c).unwrap_or("");
                let v: u64 = raw.parse().map_err(|_| {
                    err(line, Some(m), format!("`{raw}` is not a count; expected a non-negative integer number of vehicles"))
                })?;
                veh.push(v as f64);
            }
            let list = days.entry(day).or_default();
            if let Some(prev) = list.last_mut() {
                if start <= prev.start_s {
                    return Err(err(
                        line,
                        Some("start"),
                        format!(
                            "interval {start_s} of {} is out of order: it must start after the previous one ({:02}:{:02})",
                            day.name(),
                            prev.start_s / 3600,
                            prev.start_s / 60 % 60
                        ),
                    ));
                }
                prev.end_s = start;
            }
            list.push(IntervalCounts {
                start_s: start,
                end_s: DAY_S,
                veh,
            });
            lines.entry(day).or_default().push(line);
        }
        if days.is_empty() {
            return Err(err(
                2,
                None,
                "no data rows; expected one row per day and interval".into(),
            ));
        }
        check_intervals(&days, &lines, &err)?;
        let mut h = crate::Fnv::default();
        h.write(text.as_bytes());
        Ok(Counts {
            origin: origin.to_string(),
            movements,
            days,
            fingerprint: format!("{:016x}", h.finish()),
        })
    }

    fn day(&self, day: Day) -> Result<&[IntervalCounts], ScenarioError> {
        self.days
            .get(&day)
            .map(Vec::as_slice)
            .ok_or_else(|| ScenarioError::Option {
                option: "--day".into(),
                message: format!(
                    "{} has no rows for `{}`; it has {}",
                    self.origin,
                    day.name(),
                    self.days
                        .keys()
                        .map(|d| d.name())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            })
    }

    /// The counts of one day, or the weekday mean. `pick` chooses the day of a
    /// [`DaySpec::WeekdayMix`] (an index into [`Day::WEEKDAYS`]); it is called only then.
    pub fn profile(
        &self,
        spec: DaySpec,
        pick: impl FnOnce() -> usize,
    ) -> Result<DayProfile, ScenarioError> {
        match spec {
            DaySpec::One(d) => Ok(DayProfile {
                label: d.name().into(),
                intervals: self.day(d)?.to_vec(),
            }),
            DaySpec::WeekdayMix => {
                let d = Day::WEEKDAYS[pick() % Day::WEEKDAYS.len()];
                Ok(DayProfile {
                    label: d.name().into(),
                    intervals: self.day(d)?.to_vec(),
                })
            }
            DaySpec::AverageWeekday => {
                let first = self.day(Day::Sun)?;
                let mut mean: Vec<IntervalCounts> = first.to_vec();
                for d in &Day::WEEKDAYS[1..] {
                    let other = self.day(*d)?;
                    let same = other.len() == first.len()
                        && other.iter().zip(first).all(|(a, b)| a.start_s == b.start_s);
                    if !same {
                        return Err(ScenarioError::Option {
                            option: "--day weekday".into(),
                            message: format!(
                                "{}: `{}` has different intervals from `sun`; the weekday mean needs the same interval starts on sun-thu",
                                self.origin,
                                d.name()
                            ),
                        });
                    }
                    for (m, o) in mean.iter_mut().zip(other) {
                        for (a, b) in m.veh.iter_mut().zip(&o.veh) {
                            *a += b;
                        }
                    }
                }
                for m in &mut mean {
                    for a in &mut m.veh {
                        *a /= Day::WEEKDAYS.len() as f64;
                    }
                }
                Ok(DayProfile {
                    label: "weekday".into(),
                    intervals: mean,
                })
            }
        }
    }
}
