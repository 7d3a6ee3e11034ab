//! The host side of the stability-preserving RL PID tuner: the DDPG agent,
//! the episodic tuning loop, the `pidtune` command line, its JSON shapes
//! and PNG figures.
//!
//! Data flow: [`config`] → [`tuner`] (which runs `sim` episodes on the real
//! `pid-core` / `supervisor-core` and feeds [`ddpg`]) → gain tables and
//! reports written by [`cli`].

pub mod cli;
pub mod config;
pub mod ddpg;
pub mod experiments;
pub mod json;
pub mod plot;
pub mod table;
pub mod tuner;
