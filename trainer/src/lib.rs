//! The host side of the stability-preserving RL PID tuner.
//!
//! Data flows down this list: [`loop_file`] resolves a loop (plant, step
//! test, baseline, ranges, supervisor) from a TOML file or the paper's
//! settings; [`config`] adds the training keys; [`app`] does each command's
//! work — a [`session`] drives a [`tuner::Tuner`] (DDPG, [`ddpg`]) against
//! an [`runner::EpisodeRunner`] (the simulator) — and writes the outputs
//! ([`table`], [`plot`], [`json`]); [`cli`] parses flags and prints.
//! The safe Bayesian-optimisation tuner learns a [`gp`].
//! [`experiments`] reproduces the paper on top of [`app`].

pub mod app;
pub mod cli;
pub mod config;
pub mod ddpg;
mod error;
pub mod experiments;
pub mod gp;
pub mod json;
pub mod link;
pub mod loop_file;
pub mod plot;
pub mod runner;
pub mod session;
pub mod table;
pub mod tuner;

pub use config::TrainConfig;
pub use error::{Error, Result};
