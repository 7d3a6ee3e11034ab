//! The supervisor rule a table carries (format version 2): which rule, the
//! trajectory rule's budget fractions and the divergence detector's
//! settings. The supervisor (`supervisor-core`) gives them meaning; the
//! checks live here so that a table the reader accepts always builds its
//! rule.

/// Segments of an episode in a rule's trajectory.
pub const RULE_SEGMENTS: usize = 16;

/// Shortest episode a rule other than the paper's runs on.
pub const MIN_RULE_EPISODE_LEN: u32 = 2 * RULE_SEGMENTS as u32;

/// Which rule decides the supervisor's switch.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RuleKind {
    /// `RR_{n−1} > λ·R_bmk` (format version 1 tables).
    Paper,
    /// Against the benchmark episode's running cost.
    Trajectory,
    /// The paper's threshold and the divergence detector.
    Divergence,
    /// Both.
    Combined,
}

impl RuleKind {
    #[cfg(feature = "encode")]
    pub(crate) const fn code(self) -> u8 {
        match self {
            Self::Paper => 0,
            Self::Trajectory => 1,
            Self::Divergence => 2,
            Self::Combined => 3,
        }
    }

    pub(crate) const fn from_code(code: u8) -> Option<Self> {
        match code {
            0 => Some(Self::Paper),
            1 => Some(Self::Trajectory),
            2 => Some(Self::Divergence),
            3 => Some(Self::Combined),
            _ => None,
        }
    }
}

/// A rule's settings as a table stores them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RuleSettings {
    /// The rule.
    pub kind: RuleKind,
    /// The benchmark's running cost at each segment end, as a fraction of
    /// its final value (all 1 when the rule has no trajectory).
    pub trajectory: [f32; RULE_SEGMENTS],
    /// Half-cycles in a row whose error peak held that switch.
    pub divergence_rises: u8,
    /// Least ratio of a squared peak to the previous one of its sign that
    /// counts as held.
    pub divergence_decay: f32,
    /// Floor of a counted squared peak, as a fraction of `λ·R_bmk`.
    pub divergence_floor: f32,
}

impl RuleSettings {
    /// The paper's rule, with the divergence detector's defaults stored
    /// (unused).
    pub const PAPER: Self = Self {
        kind: RuleKind::Paper,
        trajectory: [1.0; RULE_SEGMENTS],
        divergence_rises: 4,
        divergence_decay: 0.9,
        divergence_floor: 0.1,
    };

    /// Fractions in `[0, 1]`, non-decreasing, the last exactly 1.
    ///
    /// ```
    /// use pid_core::RuleSettings;
    /// let mut f = [1.0f32; 16];
    /// f[0] = 0.2;
    /// assert!(RuleSettings::is_valid_trajectory(&f));
    /// f[1] = 0.1;
    /// assert!(!RuleSettings::is_valid_trajectory(&f));
    /// ```
    pub const fn is_valid_trajectory(fractions: &[f32; RULE_SEGMENTS]) -> bool {
        let mut previous = 0.0;
        let mut rest = fractions.as_slice();
        while let [fraction, tail @ ..] = rest {
            if !follows(previous, *fraction) {
                return false;
            }
            previous = *fraction;
            rest = tail;
        }
        previous == 1.0
    }

    /// `rises ≥ 1`, `decay` in `(0, 1]`, `floor` in `[0, 1]`.
    pub const fn is_valid_divergence(rises: u8, decay: f32, floor: f32) -> bool {
        rises > 0 && decay > 0.0 && decay <= 1.0 && floor >= 0.0 && floor <= 1.0
    }

    /// Every part valid, and an episode long enough for a rule other than
    /// the paper's.
    pub(crate) fn is_valid(&self, episode_len: u32) -> bool {
        Self::is_valid_trajectory(&self.trajectory)
            && Self::is_valid_divergence(
                self.divergence_rises,
                self.divergence_decay,
                self.divergence_floor,
            )
            && fits_episode(self.kind, episode_len)
    }
}

/// Whether a trajectory fraction may follow `previous` (0 before the
/// first): between it and 1, which NaN never is. A trajectory whose every
/// fraction follows the one before and whose last is 1 is valid, which one
/// pass checks, over a copy ([`RuleSettings::is_valid_trajectory`]) or a
/// table's bytes.
pub(crate) const fn follows(previous: f32, fraction: f32) -> bool {
    previous <= fraction && fraction <= 1.0
}

/// Whether an episode of `episode_len` samples is long enough for `kind`.
pub(crate) fn fits_episode(kind: RuleKind, episode_len: u32) -> bool {
    kind == RuleKind::Paper || episode_len >= MIN_RULE_EPISODE_LEN
}
