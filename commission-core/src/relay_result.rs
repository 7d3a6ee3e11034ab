//! What a settled relay oscillation says about the process.

/// The ultimate point, from the fundamentals of the last two periods of the
/// settled relay oscillations [`crate::PhaseLock`] measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RelayResult {
    /// `Ku = 1/|G|` at the phase crossover: `|U₁|/|Y₁|`, the output's
    /// fundamental over the measurement's, of the oscillations whose phase
    /// was locked to −180° (read on the line through the last two). From
    /// the fundamental rather than the describing function's `4d/(πa)`,
    /// which reads the peak of a waveform that is not a sine (a
    /// triangle's peak overstates its fundamental by 23 %).
    pub ultimate_gain: f32,
    /// `Pu`, in samples (multiply by `Δt`): `2π` over that crossover.
    pub period_samples: f32,
    /// The lead (samples) the last oscillation's switch ran with.
    pub lead: f32,
    /// Runs measured.
    pub trials: u8,
    /// The oscillation's own period, in samples: the mean of the two.
    pub oscillation_period_samples: f32,
    /// `1/|G(jω)|` at the oscillation's frequency (`|U₁|/|Y₁|`).
    pub oscillation_gain: f32,
    /// The phase of `Y₁/U₁` in degrees at the oscillation's frequency:
    /// −180 at the ultimate point; the sampled switch and the hysteresis
    /// move it.
    pub phase_deg: f32,
    /// The operating point the relay switched around.
    pub centre: f32,
    /// The hysteresis in force.
    pub hysteresis: f32,
    /// The measurement's peak-to-peak half amplitude over the two periods.
    pub amplitude: f32,
    /// The last oscillation's apparent dead time, in samples
    /// ([`crate::Oscillation::dead_time_samples`]).
    pub dead_time_samples: f32,
    /// The sample at which the last oscillation's measured window begins
    /// in its record.
    pub window_start: u32,
    /// The window's length in samples (two periods).
    pub window_len: u32,
}
