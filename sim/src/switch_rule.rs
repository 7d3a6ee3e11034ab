//! Which supervisor rule a simulated loop runs, by name; the simulator
//! measures what the rule needs (the benchmark episode's running cost for
//! the trajectory rule) and hands the core its [`Rule`].

use core::fmt;
use core::str::FromStr;
use supervisor_core::{Divergence, Rule, Trajectory};

/// A supervisor rule (SEMANTICS §5), before the loop's benchmark episode
/// has fixed its trajectory.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum SwitchRule {
    /// The paper's: `RR_{n−1} > λ·R_bmk`.
    #[default]
    Paper,
    /// Against the benchmark episode's running cost.
    Trajectory,
    /// The paper's threshold and the divergence detector.
    Divergence(Divergence),
    /// The trajectory and the divergence detector.
    Combined(Divergence),
}

impl SwitchRule {
    /// Every rule, in the order the documentation lists them.
    pub const ALL: [Self; 4] = [
        Self::Paper,
        Self::Trajectory,
        Self::Divergence(Divergence::DEFAULT),
        Self::Combined(Divergence::DEFAULT),
    ];

    /// Whether the rule needs the benchmark episode's running cost.
    pub const fn needs_trajectory(self) -> bool {
        matches!(self, Self::Trajectory | Self::Combined(_))
    }

    /// The core's rule, with `trajectory` when it needs one.
    pub fn rule(self, trajectory: Option<Trajectory>) -> Option<Rule> {
        Some(match (self, trajectory) {
            (Self::Paper, _) => Rule::Paper,
            (Self::Divergence(d), _) => Rule::Divergence(d),
            (Self::Trajectory, Some(t)) => Rule::Trajectory(t),
            (Self::Combined(d), Some(t)) => Rule::Combined(t, d),
            (Self::Trajectory | Self::Combined(_), None) => return None,
        })
    }

    /// The same rule with the divergence detector's settings `d`, when it
    /// has the detector.
    pub const fn with_divergence(self, d: Divergence) -> Self {
        match self {
            Self::Divergence(_) => Self::Divergence(d),
            Self::Combined(_) => Self::Combined(d),
            Self::Paper | Self::Trajectory => self,
        }
    }

    /// The divergence detector's settings, when it has the detector.
    pub const fn divergence(self) -> Option<Divergence> {
        match self {
            Self::Divergence(d) | Self::Combined(d) => Some(d),
            Self::Paper | Self::Trajectory => None,
        }
    }

    /// The name in configurations and on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Paper => "paper",
            Self::Trajectory => "trajectory",
            Self::Divergence(_) => "divergence",
            Self::Combined(_) => "combined",
        }
    }
}

impl fmt::Display for SwitchRule {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for SwitchRule {
    type Err = String;

    /// ```
    /// use sim::SwitchRule;
    /// use supervisor_core::Divergence;
    /// assert_eq!("combined".parse::<SwitchRule>(), Ok(SwitchRule::Combined(Divergence::DEFAULT)));
    /// assert!("fast".parse::<SwitchRule>().unwrap_err().contains("paper, trajectory"));
    /// ```
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|r| r.name() == s)
            .ok_or_else(|| {
                format!("unknown rule '{s}': use one of paper, trajectory, divergence, combined")
            })
    }
}
