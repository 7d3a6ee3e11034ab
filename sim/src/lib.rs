//! The simulated side of the tuner: plants, closed-loop step tests that
//! drive the real `pid-core` / `supervisor-core` code, metrics, stability
//! maps, the global optimum and classical tuning rules.
//!
//! Without the default `std` feature the crate is `no_std` and holds only
//! what firmware runs: [`DiscretePlant`] stepping and [`run_step_test`].
//!
//! ```
//! # #[cfg(feature = "std")] {
//! use sim::{Case, LoopSetup, Simulator};
//! let mut sim = Simulator::new(LoopSetup::paper(Case::Two))?;
//! let episode = sim.episode(sim::paper_baseline());
//! assert!(episode.metrics.mse < 15.0);
//! assert_eq!(episode.record.switched_at, None);
//! # }
//! # Ok::<(), Box<dyn core::error::Error>>(())
//! ```
#![cfg_attr(not(feature = "std"), no_std)]
#![deny(missing_docs)]

mod plant;
#[cfg(feature = "link")]
mod stand_in;
mod step_test;

pub mod paper;

pub use plant::{DiscretePlant, Plant, PlantError};
#[cfg(feature = "link")]
pub use stand_in::StandIn;
pub use step_test::{LoadDisturbance, StepTest, run_step_test};

#[cfg(feature = "std")]
mod baseline;
#[cfg(feature = "std")]
mod case;
#[cfg(feature = "std")]
mod effort;
#[cfg(feature = "std")]
mod episode;
#[cfg(feature = "std")]
pub mod identify;
#[cfg(feature = "std")]
mod lanes;
#[cfg(feature = "std")]
mod optimum;
#[cfg(feature = "std")]
mod simulator;
#[cfg(feature = "std")]
pub mod stability;
#[cfg(feature = "std")]
mod switch_rule;
#[cfg(feature = "std")]
mod tuning_rules;

#[cfg(feature = "std")]
pub use baseline::{Derivation, DesignError, Reduction, derive_baseline};
#[cfg(feature = "std")]
pub use case::Case;
#[cfg(feature = "std")]
pub use effort::Effort;
#[cfg(feature = "std")]
pub use episode::{Episode, Metrics, STATE_LEN, STATE_SAMPLES};
#[cfg(feature = "std")]
pub use lanes::{F32x8, LaneOutcome};
#[cfg(feature = "std")]
pub use optimum::{Optimum, refine_optimum, refine_optimum_from};
pub use paper::{PAPER_BASELINE, PAPER_BENCHMARK};
#[cfg(feature = "std")]
pub use paper::{PAPER_RANGES, gain_schedule, paper_baseline, paper_limits};
#[cfg(feature = "std")]
pub use plant::{
    DiscreteModel, DynamicPlant, MAX_DELAY_SAMPLES, MAX_ORDER, MAX_STIFFNESS, ModelError,
    PlantModel,
};
#[cfg(feature = "std")]
pub use simulator::{Benchmark, Direction, LoopSetup, Noise, Outcome, SetupError, Simulator};
#[cfg(feature = "std")]
pub use switch_rule::SwitchRule;
#[cfg(feature = "std")]
pub use tuning_rules::{RULE_NAMES, Sopdt, classical_rule_values, classical_rules};
