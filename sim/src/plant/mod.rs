//! Plants: continuous models, their exact ZOH discretisation (`std`), and the
//! `no_std` stepping of the discrete model.

mod discrete;
#[cfg(feature = "std")]
mod model;

pub use discrete::{DiscretePlant, PlantError};
#[cfg(feature = "std")]
pub use model::{DiscreteModel, ModelError, PlantModel};
