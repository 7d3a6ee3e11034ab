//! The host side of the stability-preserving RL PID tuner: the `pidtune`
//! command line, its JSON shapes and PNG figures.
//!
//! Data flow: `sim` runs closed-loop episodes on the real `pid-core` /
//! `supervisor-core`; this crate drives them from the command line and
//! writes what they produce.

pub mod cli;
pub mod json;
pub mod plot;
