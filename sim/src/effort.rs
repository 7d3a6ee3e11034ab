//! The effort part of an episode's cost (`[objective] effort`, SEMANTICS
//! §4): what the controller's noise amplification costs, a property of the
//! gain set on the loop's model rather than of one episode.

/// The controller's noise amplification in an episode's cost: `weight ·
/// min(NG², cap)`, `NG` the RMS of `u` per unit RMS of white measurement
/// noise on `y` ([`crate::stability::ClosedLoop::noise_gain`]) with the
/// gains the episode explored. An unstable loop, whose noise gain is
/// infinite, costs `weight · cap`: the cap keeps the cost finite and above
/// every stable gain set's that the cap admits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Effort {
    /// Weight of `NG²` in the cost, `> 0`.
    pub weight: f32,
    /// The largest `NG²` counted, `> 0`.
    pub cap: f32,
}

impl Effort {
    /// The part of the cost of a gain set of noise power `power` (`NG²`;
    /// `None`: an unstable loop).
    pub fn cost(&self, power: Option<f64>) -> f32 {
        let counted = power
            .filter(|p| p.is_finite())
            .map_or(self.cap, |p| (p as f32).min(self.cap));
        self.weight * counted
    }
}
