//! The study's metrics, computed once for every backend.

use serde::{Deserialize, Serialize};

use crate::{LaneReading, RunTotals, StepStats};

/// One of [`Metrics`]' fields, named as its JSON key (`simulate --format json`, the tables'
/// `metric` columns, the training log's episode metrics).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Metric {
    /// [`Metrics::delay_s_per_veh`].
    #[serde(rename = "delay_s_per_veh")]
    DelaySPerVeh,
    /// [`Metrics::queue_veh`].
    #[serde(rename = "queue_veh")]
    QueueVeh,
    /// [`Metrics::throughput_veh`].
    #[serde(rename = "throughput_veh")]
    ThroughputVeh,
    /// [`Metrics::co2_g_per_veh`].
    #[serde(rename = "co2_g_per_veh")]
    Co2GPerVeh,
    /// [`Metrics::fuel_g_per_veh`].
    #[serde(rename = "fuel_g_per_veh")]
    FuelGPerVeh,
    /// [`Metrics::mean_green_s`].
    #[serde(rename = "mean_green_s")]
    MeanGreenS,
    /// [`Metrics::decisions`].
    #[serde(rename = "decisions")]
    Decisions,
    /// [`Metrics::sim_seconds`].
    #[serde(rename = "sim_seconds")]
    SimSeconds,
    /// [`Metrics::wall_seconds`].
    #[serde(rename = "wall_seconds")]
    WallSeconds,
}

impl Metric {
    /// The outcomes of a run (what tables compare controllers on), in [`Metrics`]' order.
    pub const OUTCOMES: [Metric; 6] = [
        Metric::DelaySPerVeh,
        Metric::QueueVeh,
        Metric::ThroughputVeh,
        Metric::Co2GPerVeh,
        Metric::FuelGPerVeh,
        Metric::MeanGreenS,
    ];

    /// Every metric, in [`Metrics`]' field order.
    pub const ALL: [Metric; 9] = [
        Metric::DelaySPerVeh,
        Metric::QueueVeh,
        Metric::ThroughputVeh,
        Metric::Co2GPerVeh,
        Metric::FuelGPerVeh,
        Metric::MeanGreenS,
        Metric::Decisions,
        Metric::SimSeconds,
        Metric::WallSeconds,
    ];

    /// Its JSON key (the same as its serde name), e.g. `delay_s_per_veh`.
    pub fn name(self) -> &'static str {
        match self {
            Metric::DelaySPerVeh => "delay_s_per_veh",
            Metric::QueueVeh => "queue_veh",
            Metric::ThroughputVeh => "throughput_veh",
            Metric::Co2GPerVeh => "co2_g_per_veh",
            Metric::FuelGPerVeh => "fuel_g_per_veh",
            Metric::MeanGreenS => "mean_green_s",
            Metric::Decisions => "decisions",
            Metric::SimSeconds => "sim_seconds",
            Metric::WallSeconds => "wall_seconds",
        }
    }

    /// Its value in `m`.
    pub fn of(self, m: &Metrics) -> f64 {
        match self {
            Metric::DelaySPerVeh => m.delay_s_per_veh,
            Metric::QueueVeh => m.queue_veh,
            Metric::ThroughputVeh => m.throughput_veh,
            Metric::Co2GPerVeh => m.co2_g_per_veh,
            Metric::FuelGPerVeh => m.fuel_g_per_veh,
            Metric::MeanGreenS => m.mean_green_s,
            Metric::Decisions => m.decisions,
            Metric::SimSeconds => m.sim_seconds,
            Metric::WallSeconds => m.wall_seconds,
        }
    }
}

impl std::fmt::Display for Metric {
    /// Its JSON key (padded as asked, e.g. `{:>22}`).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// Summary metrics of one run (the `simulate --format json` keys).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    /// Total vehicle-seconds halting (v < 0.1 m/s) in the network ÷ vehicles departed.
    pub delay_s_per_veh: f64,
    /// Time-average number of halting vehicles on the controlled lanes.
    pub queue_veh: f64,
    /// Vehicles departed (inserted) within the horizon.
    pub throughput_veh: f64,
    /// HBEFA4 CO2 of arrived vehicles ÷ arrived vehicles, g.
    pub co2_g_per_veh: f64,
    /// HBEFA4 fuel of arrived vehicles ÷ arrived vehicles, g.
    pub fuel_g_per_veh: f64,
    /// Mean green duration chosen, s.
    pub mean_green_s: f64,
    /// Number of green decisions.
    pub decisions: f64,
    /// Simulated seconds.
    pub sim_seconds: f64,
    /// Wall-clock seconds of the run.
    pub wall_seconds: f64,
}

/// Metrics of one hour of the day, for the figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HourMetrics {
    /// Hour of the day, 0-based (the hour of the run's steps `3600·hour ..< 3600·(hour+1)`).
    pub hour: u32,
    /// Vehicle-seconds halting in the hour ÷ vehicles departed in the hour.
    pub delay_s_per_veh: f64,
    /// Time-average number of halting vehicles on the controlled lanes in the hour.
    pub queue_veh: f64,
    /// Mean of the greens that started in the hour (NaN-free: 0 when none started).
    pub mean_green_s: f64,
    /// Vehicles departed (inserted) in the hour.
    pub departed_veh: f64,
}

#[derive(Debug, Clone, Default)]
struct Acc {
    halting_veh_s: f64,
    queue_sum: f64,
    steps: u64,
    departed: u64,
    green_sum_s: f64,
    greens: u64,
}

/// Accumulates the metrics step by step.
#[derive(Debug, Clone, Default)]
pub struct MetricsRecorder {
    total: Acc,
    hours: Vec<Acc>,
}

impl MetricsRecorder {
    /// An empty recorder.
    pub fn new() -> Self {
        Self::default()
    }

    fn hour(&mut self, time_s: u32) -> &mut Acc {
        let h = (time_s / 3600) as usize;
        if self.hours.len() <= h {
            self.hours.resize(h + 1, Acc::default());
        }
        &mut self.hours[h]
    }

    /// Records the step that ran at `time_s` (0-based).
    pub fn record_step(&mut self, time_s: u32, stats: &StepStats, readings: &[LaneReading]) {
        let queue: u32 = readings.iter().map(|r| r.halting).sum();
        let add = |a: &mut Acc| {
            a.halting_veh_s += f64::from(stats.halting);
            a.queue_sum += f64::from(queue);
            a.steps += 1;
            a.departed += u64::from(stats.departed);
        };
        add(&mut self.total);
        add(self.hour(time_s));
    }

    /// Records a green of `green_s` seconds starting at `time_s`.
    pub fn record_green(&mut self, time_s: u32, green_s: f64) {
        self.total.green_sum_s += green_s;
        self.total.greens += 1;
        let h = self.hour(time_s);
        h.green_sum_s += green_s;
        h.greens += 1;
    }

    /// Final metrics, given the run's totals and the wall time.
    pub fn finish(&self, emissions: &RunTotals, wall_seconds: f64) -> Metrics {
        let t = &self.total;
        let per = |x: f64, n: f64| if n > 0.0 { x / n } else { 0.0 };
        let arrived = emissions.arrived as f64;
        Metrics {
            delay_s_per_veh: per(t.halting_veh_s, t.departed as f64),
            queue_veh: per(t.queue_sum, t.steps as f64),
            throughput_veh: t.departed as f64,
            co2_g_per_veh: per(emissions.co2_mg / 1000.0, arrived),
            fuel_g_per_veh: per(emissions.fuel_mg / 1000.0, arrived),
            mean_green_s: per(t.green_sum_s, t.greens as f64),
            decisions: t.greens as f64,
            sim_seconds: t.steps as f64,
            wall_seconds,
        }
    }

    /// The hourly series.
    pub fn hourly(&self) -> Vec<HourMetrics> {
        let per = |x: f64, n: f64| if n > 0.0 { x / n } else { 0.0 };
        self.hours
            .iter()
            .enumerate()
            .map(|(h, a)| HourMetrics {
                hour: h as u32,
                delay_s_per_veh: per(a.halting_veh_s, a.departed as f64),
                queue_veh: per(a.queue_sum, a.steps as f64),
                mean_green_s: per(a.green_sum_s, a.greens as f64),
                departed_veh: a.departed as f64,
            })
            .collect()
    }
}
