//! Switch rules beside the paper's (SEMANTICS §5): a budget that follows the
//! benchmark episode's own running cost, and a detector of an oscillation
//! that does not decay. The budget steps at the ends of [`SEGMENTS`] equal
//! segments of the episode and the detector acts when a half-cycle of the
//! error ends; in between, the per-sample check stays one compare.

use crate::SupervisorError;
use pid_core::{RULE_SEGMENTS, RuleKind, RuleSettings};

/// Segments of an episode: the trajectory rule's budget steps.
#[allow(clippy::cast_possible_truncation)] // 16
pub const SEGMENTS: u32 = RULE_SEGMENTS as u32;

/// Shortest episode a rule other than the paper's runs on: two samples per
/// segment at least.
pub const MIN_RULE_EPISODE_LEN: u32 = pid_core::MIN_RULE_EPISODE_LEN;

/// Which rule decides the switch to the baseline.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rule {
    /// The paper's: `RR_{n−1} > λ·R_bmk`.
    Paper,
    /// `RR_{n−1}` against the benchmark episode's own running cost, scaled
    /// so that it ends at `λ·R_bmk` ([`Trajectory`]).
    Trajectory(Trajectory),
    /// The paper's threshold, and a switch when the error energy rises
    /// segment after segment ([`Divergence`]).
    Divergence(Divergence),
    /// Both.
    Combined(Trajectory, Divergence),
}

impl Rule {
    /// The trajectory part, if any.
    pub const fn trajectory(&self) -> Option<&Trajectory> {
        match self {
            Self::Trajectory(t) | Self::Combined(t, _) => Some(t),
            Self::Paper | Self::Divergence(_) => None,
        }
    }

    /// The divergence part, if any.
    pub const fn divergence(&self) -> Option<&Divergence> {
        match self {
            Self::Divergence(d) | Self::Combined(_, d) => Some(d),
            Self::Paper | Self::Trajectory(_) => None,
        }
    }

    /// The rule as a gain table stores it.
    pub fn settings(&self) -> RuleSettings {
        let mut s = RuleSettings::PAPER;
        s.kind = match self {
            Self::Paper => RuleKind::Paper,
            Self::Trajectory(_) => RuleKind::Trajectory,
            Self::Divergence(_) => RuleKind::Divergence,
            Self::Combined(..) => RuleKind::Combined,
        };
        if let Some(t) = self.trajectory() {
            s.trajectory = t.fractions;
        }
        if let Some(d) = self.divergence() {
            s.divergence_rises = d.rises;
            s.divergence_decay = d.decay;
            s.divergence_floor = d.floor;
        }
        s
    }

    /// The rule a gain table stores.
    ///
    /// # Errors
    /// [`SupervisorError::InvalidTrajectory`] or
    /// [`SupervisorError::InvalidDivergence`]; never for a checked table.
    pub fn from_settings(s: &RuleSettings) -> Result<Self, SupervisorError> {
        let trajectory = || Trajectory::new(s.trajectory);
        let divergence =
            || Divergence::new(s.divergence_rises, s.divergence_decay, s.divergence_floor);
        Ok(match s.kind {
            RuleKind::Paper => Self::Paper,
            RuleKind::Trajectory => Self::Trajectory(trajectory()?),
            RuleKind::Divergence => Self::Divergence(divergence()?),
            RuleKind::Combined => Self::Combined(trajectory()?, divergence()?),
        })
    }

    /// Its name in configurations: `paper`, `trajectory`, `divergence`,
    /// `combined`.
    pub const fn name(&self) -> &'static str {
        match self {
            Self::Paper => "paper",
            Self::Trajectory(_) => "trajectory",
            Self::Divergence(_) => "divergence",
            Self::Combined(..) => "combined",
        }
    }
}

/// The benchmark episode's running cost at the end of each segment, as a
/// fraction of its final value: the budget of segment `k` is
/// `λ·R_bmk·fraction[k]`. Within a segment the budget is the cost the
/// benchmark had reached by the segment's *end*, so the benchmark episode
/// itself never exceeds it (its cost only grows), while a loop that falls
/// behind the benchmark early is switched early instead of at the end.
///
/// ```
/// use supervisor_core::Trajectory;
/// let mut cost = [0.0; 16];
/// for (k, c) in cost.iter_mut().enumerate() {
///     *c = 10.0 * (1.0 - 0.5f32.powi(k as i32 + 1)); // fast at first
/// }
/// let t = Trajectory::from_running_cost(cost)?;
/// assert_eq!(t.fractions()[15], 1.0);
/// assert!((t.fractions()[0] - 0.5 / (1.0 - 0.5f32.powi(16))).abs() < 1e-6);
/// assert!(Trajectory::from_running_cost([0.0; 16]).is_err());
/// # Ok::<(), supervisor_core::SupervisorError>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trajectory {
    fractions: [f32; SEGMENTS as usize],
}

impl Trajectory {
    /// The benchmark episode's running reward at the end of each segment
    /// (after sample `⌊(k+1)·T/16⌋ − 1`).
    ///
    /// # Errors
    /// [`SupervisorError::InvalidTrajectory`] unless the costs are finite,
    /// `≥ 0`, non-decreasing and the last is above zero.
    pub fn from_running_cost(cost: [f32; SEGMENTS as usize]) -> Result<Self, SupervisorError> {
        let Some(&last) = cost.last() else {
            return Err(SupervisorError::InvalidTrajectory);
        };
        if !(last.is_finite() && last > 0.0) {
            return Err(SupervisorError::InvalidTrajectory);
        }
        let mut fractions = [0.0; SEGMENTS as usize];
        for (f, c) in fractions.iter_mut().zip(cost) {
            *f = c / last;
        }
        if let Some(f) = fractions.last_mut() {
            *f = 1.0;
        }
        Self::new(fractions)
    }

    /// Fractions as stored (a gain table's).
    ///
    /// # Errors
    /// [`SupervisorError::InvalidTrajectory`] unless every fraction lies in
    /// `[0, 1]`, they do not decrease, and the last is 1.
    pub const fn new(fractions: [f32; SEGMENTS as usize]) -> Result<Self, SupervisorError> {
        if !RuleSettings::is_valid_trajectory(&fractions) {
            return Err(SupervisorError::InvalidTrajectory);
        }
        Ok(Self { fractions })
    }

    /// The fractions of the final budget, one per segment.
    pub const fn fractions(&self) -> &[f32; SEGMENTS as usize] {
        &self.fractions
    }
}

/// Switch when the error's oscillation stops decaying: the squared-error
/// peak of each half-cycle is compared with the last peak of the same sign,
/// and `rises` half-cycles in a row whose peak is at least `decay` times
/// that one switch. A half-cycle begins when the error crosses to the other
/// side *and past the floor* (`e² > floor × λ·R_bmk`): hysteresis, so that
/// measurement noise below the floor never ends one. An oscillation that grows or holds, however
/// slowly, does this within a few periods, long before its running reward
/// reaches the threshold (if it ever does within the episode); a stable
/// loop's peaks shrink by a factor `ρ^{2P}` per period `P`, and the floor
/// keeps noise on a settled loop from counting.
///
/// ```
/// use supervisor_core::Divergence;
/// let d = Divergence::new(3, 0.9, 0.01)?;
/// assert_eq!((d.rises(), d.decay(), d.floor()), (3, 0.9, 0.01));
/// assert!(Divergence::new(0, 0.9, 0.01).is_err());
/// assert!(Divergence::new(3, 1.5, 0.01).is_err());
/// assert!(Divergence::new(3, 0.9, f32::NAN).is_err());
/// # Ok::<(), supervisor_core::SupervisorError>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Divergence {
    rises: u8,
    decay: f32,
    floor: f32,
}

impl Divergence {
    /// The rule's defaults (measured on the paper's grids:
    /// docs/BENCHMARKS.md, "Supervisor rules").
    pub const DEFAULT: Self = Self {
        rises: 4,
        decay: 0.9,
        floor: 0.1,
    };

    /// `rises ≥ 1`, `decay` in `(0, 1]`, `floor` in `[0, 1]`.
    ///
    /// # Errors
    /// [`SupervisorError::InvalidDivergence`].
    pub const fn new(rises: u8, decay: f32, floor: f32) -> Result<Self, SupervisorError> {
        if !RuleSettings::is_valid_divergence(rises, decay, floor) {
            return Err(SupervisorError::InvalidDivergence);
        }
        Ok(Self {
            rises,
            decay,
            floor,
        })
    }

    /// Half-cycles in a row whose peak did not decay that switch.
    pub const fn rises(&self) -> u8 {
        self.rises
    }

    /// The least ratio of a squared peak to the previous one of the same
    /// sign that counts as not decaying.
    pub const fn decay(&self) -> f32 {
        self.decay
    }

    /// The floor of a counted squared peak, as a fraction of `λ·R_bmk`.
    pub const fn floor(&self) -> f32 {
        self.floor
    }
}
