//! What the reproduction's experiments found, typed: each case's runs with its controllers
//! found by name ([`Row`]), the ablation, the SUMO confirmation, the stage times. `reproduce`
//! computes a [`Study`]; `report` writes it.

use std::path::PathBuf;

use crate::evaluate::ControllerRuns;
use crate::figures::Series;
use crate::published::ByController;
use crate::run::Inputs;

/// The rows of the tables that the report refers to by name (the classical baselines beyond
/// these are named by their thresholds).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Row {
    /// The PPO policy trained with the per-second reward form.
    Ppo,
    /// The PPO policy trained with the study's reward form (experiment 1 only).
    PpoStudyForm,
    /// Fixed-time, the scenario's fixed green.
    Fixed,
    /// The study's actuated rule, T = 50.
    Actuated,
}

impl Row {
    /// The rows the study reports.
    pub const STUDY: [Row; 3] = [Row::Ppo, Row::Fixed, Row::Actuated];

    /// The row's controller name in the tables.
    pub fn name(self) -> &'static str {
        match self {
            Row::Ppo => "ppo",
            Row::PpoStudyForm => "ppo (study form)",
            Row::Fixed => crate::evaluate::FIXED,
            Row::Actuated => crate::evaluate::ACTUATED,
        }
    }

    /// The row named `controller`, if it is one of these.
    pub fn named(controller: &str) -> Option<Row> {
        [Row::Ppo, Row::PpoStudyForm, Row::Fixed, Row::Actuated]
            .into_iter()
            .find(|r| r.name() == controller)
    }
}

/// PPO's delay over the training seeds: each seed's policy evaluated on the same cases and
/// seeds (present with two training seeds or more).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spread {
    /// Policies, one per training seed.
    pub policies: usize,
    /// Mean of the per-policy mean delays, s/veh.
    pub mean_delay_s_per_veh: f64,
    /// Standard deviation of the per-policy mean delays, s/veh.
    pub std_delay_s_per_veh: f64,
}

/// One evaluated case: every controller on one day and demand, in table order.
#[derive(Debug, Clone)]
pub struct CaseRuns {
    /// The case's label in the every-baseline table, e.g. `weekday ×1 (exp. 1)`.
    pub label: String,
    /// PPO, the study's baselines, then the classical ones.
    pub runs: Vec<ControllerRuns>,
    /// PPO's delay over the training seeds.
    pub spread: Option<Spread>,
}

impl CaseRuns {
    /// The runs of `row`.
    pub fn get(&self, row: Row) -> &ControllerRuns {
        self.runs
            .iter()
            .find(|r| r.controller == row.name())
            .expect("every case evaluates PPO and the study's baselines")
    }

    /// The mean delay of `row`, s/veh.
    pub fn delay_s(&self, row: Row) -> f64 {
        self.get(row).mean_delay_s()
    }

    /// The classical controller (every row but PPO's) with the lowest mean delay.
    pub fn best_baseline(&self) -> &ControllerRuns {
        self.runs
            .iter()
            .filter(|r| !r.controller.starts_with("ppo"))
            .min_by(|a, b| a.mean_delay_s().total_cmp(&b.mean_delay_s()))
            .expect("baselines evaluated")
    }
}

/// A case of experiments 2 and 3, with the study's delays for it.
#[derive(Debug, Clone)]
pub struct PublishedCase {
    /// 2 or 3.
    pub experiment: u32,
    /// Its section title, e.g. `×0.85` or `fri`.
    pub title: String,
    /// File-name tag of its figures, e.g. `85` or `fri`.
    pub tag: String,
    /// Its key in `results.json`, e.g. `x0.85` or `fri`.
    pub key: String,
    /// The study's delays, s/veh.
    pub published: ByController,
    /// Its day and demand.
    pub inputs: Inputs,
    /// The runs.
    pub case: CaseRuns,
}

/// One reward variant of experiment 4, averaged over demand ×0.85, ×1.0, ×1.15.
#[derive(Debug, Clone)]
pub struct AblationRow {
    /// The variant (its policy's name).
    pub variant: &'static str,
    /// Delay, s/veh.
    pub delay_s_per_veh: f64,
    /// Queue, veh.
    pub queue_veh: f64,
    /// CO2, g/veh.
    pub co2_g_per_veh: f64,
    /// The variant's delay over the training seeds.
    pub spread: Option<Spread>,
}

/// Experiment 4: the reward ablation.
#[derive(Debug, Clone)]
pub struct Ablation {
    /// The variants, in the study's order.
    pub rows: Vec<AblationRow>,
    /// Fixed-time's delay averaged as the variants', s/veh.
    pub fixed_delay_s_per_veh: f64,
    /// The actuated rule's delay averaged as the variants', s/veh.
    pub actuated_delay_s_per_veh: f64,
}

/// One case of experiments 1 and 2 on both backends.
#[derive(Debug, Clone)]
pub struct SumoCase {
    /// Demand scale of the average weekday.
    pub scale: f64,
    /// PPO and the study's baselines on the native engine.
    pub native: Vec<ControllerRuns>,
    /// The same on SUMO.
    pub sumo: Vec<ControllerRuns>,
}

/// Training steps, horizon and rollout length of the trainings.
#[derive(Debug, Clone, Copy)]
pub struct Settings {
    /// Steps (decisions) per training.
    pub timesteps: u64,
    /// Simulated seconds per episode and evaluation run.
    pub horizon_s: u32,
    /// Steps per rollout.
    pub n_steps: usize,
}

/// Everything the experiments found, for [`crate::report::write`].
#[derive(Debug, Clone)]
pub struct Study {
    /// The trainings' settings.
    pub settings: Settings,
    /// The average weekday at demand ×1, the base of every case.
    pub base: Inputs,
    /// Each policy's name and directories (one per training seed).
    pub trained: Vec<(&'static str, Vec<PathBuf>)>,
    /// The tuned thresholds of the actuated rule and max-pressure, veh.
    pub tuned_thresholds_veh: (f64, f64),
    /// Experiment 1: the average weekday.
    pub exp1: CaseRuns,
    /// Experiment 2: demand ±15%.
    pub exp2: Vec<PublishedCase>,
    /// Experiment 3: the weekday-mix policy on Friday and Saturday.
    pub exp3: Vec<PublishedCase>,
    /// Experiment 4: the reward ablation.
    pub exp4: Ablation,
    /// Each policy's training curve (steps in thousands, episode delay).
    pub curves: Vec<Series>,
    /// Experiment 5: sensing faults behind the safety envelope.
    pub sensing: crate::sensing::Sensing,
    /// Experiments 1 and 2 on both backends (with `confirm_on_sumo`).
    pub sumo: Vec<SumoCase>,
    /// The best learned controller against every other, on every case.
    pub contenders: crate::contenders::Contenders,
    /// Wall seconds of each stage.
    pub stages: Vec<(String, f64)>,
}
