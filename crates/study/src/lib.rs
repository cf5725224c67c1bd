//! # greentime-study
//!
//! The study's runs, over the domain crates: a day of any controller on either backend
//! ([`run`]), the PPO environment over the decision loop ([`traffic_env`]), a trained policy as a
//! controller ([`policy_controller`]), training ([`train`]) and evaluation against the baselines
//! ([`evaluate`]).

pub mod evaluate;
pub mod experiments;
pub mod figures;
pub mod output;
pub mod policy_controller;
pub mod published;
pub mod report;
pub mod reproduce;
pub mod run;
pub mod saturation;
pub mod traffic_env;
pub mod train;
pub mod train_log;

pub use policy_controller::PolicyController;
pub use run::{Backend, Inputs, mean_std, run_on};
