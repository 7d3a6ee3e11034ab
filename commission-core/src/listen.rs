//! The operating point and noise band of a record held at the relay's
//! bias, which the host reads before it switches.

/// The hysteresis in noise standard deviations, when it is measured:
/// three keep a Gaussian measurement from switching the relay back within
/// a sample more than once in ~700.
pub const HYSTERESIS_SIGMAS: f32 = 3.0;

/// Samples of the record at the bias that are listened to, by default
/// (the last ones).
pub const DEFAULT_LISTEN: u32 = 32;

/// The mean and spread of a record held at one output.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Listened {
    /// The mean: the operating point the relay switches around.
    pub centre: f32,
    /// The sample standard deviation (0 for fewer than two samples).
    pub spread: f32,
}

impl Listened {
    /// The mean and spread of `y` (Welford's running sums); `None` for an
    /// empty record or one that is not finite.
    pub fn of(y: &[f32]) -> Option<Self> {
        let (mut mean, mut squares, mut n) = (0.0f64, 0.0f64, 0.0f64);
        for &sample in y {
            let sample = f64::from(sample);
            n += 1.0;
            let delta = sample - mean;
            mean += delta / n;
            squares += delta * (sample - mean);
        }
        let spread = if n > 1.0 {
            libm::sqrt(squares / (n - 1.0))
        } else {
            0.0
        };
        (n > 0.0 && mean.is_finite() && spread.is_finite()).then_some(Self {
            centre: mean as f32,
            spread: spread as f32,
        })
    }

    /// [`HYSTERESIS_SIGMAS`] noise deviations.
    pub fn hysteresis(&self) -> f32 {
        HYSTERESIS_SIGMAS * self.spread
    }
}
