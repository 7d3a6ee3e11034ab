//! What happened in one episode.

/// The supervisor's account of an episode (SEMANTICS §5). The explored gains are
/// the caller's own (it proposed them); the implemented ones are the
/// baseline when `switched_at` is set.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct EpisodeRecord {
    /// Sample at which the loop switched to the baseline, if it did.
    pub switched_at: Option<u32>,
    /// `RR_{n−1}` that triggered the switch.
    pub reward_at_switch: Option<f32>,
    /// `RR` so far: `Σ e²/T` over the samples seen. After `T` samples it is
    /// the episode's MSE, and the RL reward is its negative.
    pub running_reward: f32,
    /// Samples seen in this episode, faulted ones included.
    pub samples: u32,
    /// Samples whose measurement or setpoint was not finite (saturating at
    /// 65 535); they add nothing to `RR`.
    pub faults: u16,
    /// Switched, or past the threshold that the next sample's check would
    /// apply: an episode that crosses it with its last sample, which no
    /// check sees, is failed too, so that its gains are never adopted.
    pub failed: bool,
}
