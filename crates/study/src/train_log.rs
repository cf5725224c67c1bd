//! The training log `train_log.csv`: one [`TrainLogRow`] per rollout, written as training goes
//! (appended on a resume) and read back for the learning curves.

use std::path::Path;

use anyhow::{Context, Result};
use greentime_rl::RolloutLog;
use greentime_simulator::Metric;
use serde::{Deserialize, Serialize, Serializer};

/// The log's file name in a policy directory.
pub const LOG_FILE: &str = "train_log.csv";

/// One rollout of the log: its progress, the update's statistics and the mean metrics of the
/// episodes that ended in it.
///
/// Numbers are written as Rust's `Display` writes them (the shortest text that reads back
/// the same value, never in exponent form); a missing value is an empty cell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainLogRow {
    /// 1-based rollout index.
    pub rollout: u64,
    /// Env steps done so far.
    pub timesteps: u64,
    /// Mean raw reward per step in the rollout.
    #[serde(serialize_with = "display")]
    pub mean_reward: f64,
    /// Episodes finished in the rollout.
    pub episodes: usize,
    /// Mean return of those episodes.
    #[serde(serialize_with = "display_opt")]
    pub episode_return: Option<f64>,
    /// The update's mean clipped surrogate loss.
    #[serde(serialize_with = "display")]
    pub policy_loss: f64,
    /// The update's mean value loss.
    #[serde(serialize_with = "display")]
    pub value_loss: f64,
    /// The update's mean policy entropy.
    #[serde(serialize_with = "display")]
    pub entropy: f64,
    /// The update's approximate KL.
    #[serde(serialize_with = "display")]
    pub approx_kl: f64,
    /// The update's clip fraction.
    #[serde(serialize_with = "display")]
    pub clip_fraction: f64,
    /// Explained variance of the rollout's values.
    #[serde(serialize_with = "display")]
    pub explained_variance: f64,
    /// The policy's standard deviation after the update.
    #[serde(serialize_with = "display")]
    pub std: f64,
    /// Mean delay of the episodes that ended, s/veh.
    #[serde(serialize_with = "display_opt")]
    pub episode_delay_s_per_veh: Option<f64>,
    /// Mean green chosen in those episodes, s.
    #[serde(serialize_with = "display_opt")]
    pub episode_mean_green_s: Option<f64>,
}

impl TrainLogRow {
    /// The row of a rollout's log.
    pub fn of(log: &RolloutLog) -> TrainLogRow {
        let extra = |k: Metric| {
            log.extra
                .iter()
                .find(|(n, _)| n == k.name())
                .map(|(_, v)| *v)
        };
        let u = &log.update;
        TrainLogRow {
            rollout: log.rollout,
            timesteps: log.num_timesteps,
            mean_reward: log.mean_reward,
            episodes: log.episodes,
            episode_return: log.ep_return_mean,
            policy_loss: u.policy_loss,
            value_loss: u.value_loss,
            entropy: u.entropy,
            approx_kl: u.approx_kl,
            clip_fraction: u.clip_fraction,
            explained_variance: u.explained_variance,
            std: u.std,
            episode_delay_s_per_veh: extra(Metric::DelaySPerVeh),
            episode_mean_green_s: extra(Metric::MeanGreenS),
        }
    }
}

fn display<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    s.collect_str(v)
}

fn display_opt<S: Serializer>(v: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
    match v {
        Some(v) => s.collect_str(v),
        None => s.serialize_none(),
    }
}

/// Reads a policy directory's training log.
pub fn read_log(dir: &Path) -> Result<Vec<TrainLogRow>> {
    let path = dir.join(LOG_FILE);
    let mut r =
        csv::Reader::from_path(&path).with_context(|| format!("cannot read {}", path.display()))?;
    r.deserialize()
        .collect::<Result<_, _>>()
        .with_context(|| format!("cannot read {}", path.display()))
}

/// The learning curve of a log: (thousands of env steps, episode delay s/veh) of each rollout
/// in which an episode ended.
pub fn delay_curve(log: &[TrainLogRow]) -> Vec<(f64, f64)> {
    log.iter()
        .filter_map(|r| {
            r.episode_delay_s_per_veh
                .map(|d| (r.timesteps as f64 / 1000.0, d))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_are_written_as_display_writes_numbers_and_read_back() {
        let row = TrainLogRow {
            rollout: 3,
            timesteps: 6144,
            mean_reward: 1.0,
            episodes: 0,
            episode_return: None,
            policy_loss: -1e-7,
            value_loss: 0.1 + 0.2,
            entropy: 1.4189,
            approx_kl: 0.0,
            clip_fraction: 0.25,
            explained_variance: f64::NAN,
            std: 1.0,
            episode_delay_s_per_veh: Some(31.5),
            episode_mean_green_s: None,
        };
        let mut w = csv::Writer::from_writer(Vec::new());
        w.serialize(&row).unwrap();
        let text = String::from_utf8(w.into_inner().unwrap()).unwrap();
        assert_eq!(
            text,
            "rollout,timesteps,mean_reward,episodes,episode_return,policy_loss,value_loss,entropy,approx_kl,clip_fraction,explained_variance,std,episode_delay_s_per_veh,episode_mean_green_s\n\
             3,6144,1,0,,-0.0000001,0.30000000000000004,1.4189,0,0.25,NaN,1,31.5,\n"
        );
        let back: TrainLogRow = csv::Reader::from_reader(text.as_bytes())
            .deserialize()
            .next()
            .unwrap()
            .unwrap();
        assert!(back.explained_variance.is_nan());
        assert_eq!(
            TrainLogRow {
                explained_variance: 0.0,
                ..back
            },
            TrainLogRow {
                explained_variance: 0.0,
                ..row
            }
        );
    }
}
