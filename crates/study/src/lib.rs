//! # greentime-study
//!
//! The study on the domain crates: everything `greentime`'s study commands do, as a library.
//!
//! * Runs: a day of any controller on the native engine or SUMO ([`run`]: [`Inputs`], the
//!   scenario with its demand; [`run_on`]).
//! * Learning: the PPO environment over the decision loop ([`traffic_env`]), training with its
//!   log and checkpoints ([`train`], [`train_log`]), a trained policy as a controller
//!   ([`policy_controller`]).
//! * Evaluation: a policy next to the baselines on the same seeds, threshold grid searches
//!   ([`evaluate`]); saturation flows measured on a backend, Webster's input ([`saturation`]).
//! * The reproduction of the study's four experiments and experiment 5 ([`reproduce`]), typed results
//!   ([`experiments`]) held against the study's published numbers ([`published`]) and written
//!   as a report ([`report`]: Markdown, SVG figures from [`figures`], JSON, CSV, manifest);
//!   experiment 5, sensing faults behind `serve`'s safety envelope ([`sensing`]); the best
//!   learned controller (`train --preset best`: [`preset`]) against every other controller and
//!   the floor on every case ([`contenders`], reported by [`contenders_report`]).
//! * Outputs: files written whole, with their provenance ([`output`]).

#![warn(missing_docs)]

pub mod baselines;
pub mod contenders;
pub mod contenders_report;
pub mod dagger;
pub mod evaluate;
pub mod experiments;
pub mod figures;
pub mod lookahead;
pub mod output;
pub mod policy_controller;
pub mod preset;
pub mod published;
pub mod report;
pub mod reproduce;
mod reproduce_train;
pub mod run;
pub mod saturation;
pub mod select;
pub mod sensing;
pub mod teacher;
pub mod traffic_env;
pub mod train;
pub mod train_log;

pub use policy_controller::PolicyController;
pub use run::{Backend, Inputs, mean_std, run_on};
