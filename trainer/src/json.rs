//! JSON shapes shared by the subcommands.

use pid_core::Gains;
use serde::Serialize;

/// `{kp, ti, td}`.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct GainsJson {
    pub kp: f32,
    pub ti: f32,
    pub td: f32,
}

impl From<Gains> for GainsJson {
    fn from(g: Gains) -> Self {
        Self {
            kp: g.kp(),
            ti: g.ti(),
            td: g.td(),
        }
    }
}

/// `{kp, ti, td, mse}`.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct ScoredGains {
    pub kp: f32,
    pub ti: f32,
    pub td: f32,
    pub mse: f32,
}

impl ScoredGains {
    pub fn new(g: Gains, mse: f32) -> Self {
        Self {
            kp: g.kp(),
            ti: g.ti(),
            td: g.td(),
            mse,
        }
    }
}

/// Pretty JSON.
///
/// # Errors
/// [`crate::Error::Json`] (a map with non-string keys, a failing
/// `Serialize`).
pub fn to_string<T: Serialize>(value: &T) -> crate::Result<String> {
    Ok(serde_json::to_string_pretty(value)?)
}
