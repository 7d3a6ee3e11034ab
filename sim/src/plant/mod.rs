//! Plants: continuous models, their exact ZOH discretisation (`std`), and the
//! `no_std` stepping of the discrete model.

mod discrete;
#[cfg(feature = "std")]
mod dynamic;
#[cfg(feature = "std")]
mod model;

pub use discrete::{DiscretePlant, Plant, PlantError};
#[cfg(feature = "std")]
pub use dynamic::DynamicPlant;
#[cfg(feature = "std")]
pub use model::{
    DiscreteModel, MAX_DELAY_SAMPLES, MAX_ORDER, MAX_STIFFNESS, ModelError, PlantModel,
};
