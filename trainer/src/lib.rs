//! `pidtune`, the host side of the stability-preserving RL PID tuner: its
//! application layer, CLI and figures, on the `loop_file`, `tuners` and
//! `runners` crates.
//!
//! Data flows down this list: [`config`] reads a TOML file over a preset
//! and hands its loop tables to the `loop_file` crate, which resolves the
//! loop (plant, step test, baseline, ranges, supervisor), and its training
//! keys to the `tuners` crate; [`app`] does each command's work — a
//! [`session`] drives a [`tuners::Tuner`] (DDPG or safe-bo) against a
//! [`runners::EpisodeRunner`] (the simulator, a device) — and writes the
//! outputs ([`app::table`], [`plot`], [`json`]; files through [`fs`]);
//! [`cli`] parses flags and prints. [`experiments`] reproduces the paper on
//! top of [`app`].

pub mod app;
pub mod cli;
pub mod config;
mod error;
pub mod experiments;
pub mod fs;
pub mod plot;
pub mod report;
pub mod session;

pub use config::TrainConfig;
pub use error::{EXIT_LINK, Error, Result};
