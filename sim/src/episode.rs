//! A recorded episode: trajectories, the RL state, and the metrics of SEMANTICS §4.

use pid_core::Gains;
use supervisor_core::EpisodeRecord;

/// Number of samples of each signal in the RL state (`T/i` with `i = T/10`).
pub const STATE_SAMPLES: usize = 10;
/// Length of the RL state: 10 samples each of `y`, `u` and `r` (`n_s = 30`).
pub const STATE_LEN: usize = 3 * STATE_SAMPLES;

/// Performance figures of one step test (SEMANTICS §4). Sums are plain sums over
/// samples, as SEMANTICS §4 defines `ISE = T·MSE`; multiply by `Δt` for time integrals.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Metrics {
    /// Mean squared error `Σe²/T`: the running reward at the end; the RL
    /// reward is its negative. An `[objective]` episode's weighs its load
    /// part (`LoadDisturbance::weight`, SEMANTICS §4).
    pub mse: f32,
    /// `Σe²` (`= T·MSE` without a load part's weight).
    pub ise: f64,
    /// `Σ|e|`.
    pub iae: f64,
    /// How far `y` goes past the setpoint in the step's direction, in % of
    /// the step; 0 without overshoot.
    pub overshoot_pct: f64,
    /// First time (s) after which `y` stays within 2 % of the step around
    /// the setpoint; `None` when it is outside at the end.
    pub settling_time: Option<f64>,
    /// Time (s) from 10 % to 90 % of the step; `None` if 90 % is never
    /// reached.
    pub rise_time: Option<f64>,
    /// `max |u|`.
    pub peak_abs_u: f32,
    /// `max y`.
    pub max_y: f32,
    /// `min y`.
    pub min_y: f32,
}

impl Metrics {
    /// Computes the metrics of trajectories `y`, `u` (from rest at `y[0]`)
    /// towards `setpoint`; `mse` is taken from the supervisor's record so
    /// that host and firmware report the same f32 number.
    ///
    /// ```
    /// use sim::Metrics;
    /// let y = [0.0, 0.5, 1.1, 1.0, 1.0];
    /// let u = [2.0, -3.0, 1.0, 1.0, 1.0];
    /// let m = Metrics::compute(&y, &u, 1.0, 1.0, 0.302);
    /// assert!((m.overshoot_pct - 10.0).abs() < 1e-5);
    /// assert_eq!(m.rise_time, Some(1.0));      // 10 % at n=1, 90 % at n=2
    /// assert_eq!(m.settling_time, Some(3.0));  // inside ±2 % from n=3
    /// assert!((m.iae - 1.6).abs() < 1e-6);
    /// assert_eq!(m.peak_abs_u, 3.0);
    /// ```
    pub fn compute(y: &[f32], u: &[f32], setpoint: f32, sample_time: f64, mse: f32) -> Self {
        let r = f64::from(setpoint);
        let start = y.first().map_or(0.0, |&v| f64::from(v));
        let step = (r - start).abs();
        let mut ise = 0.0;
        let mut iae = 0.0;
        let mut max_y = f32::NEG_INFINITY;
        let mut min_y = f32::INFINITY;
        for &v in y {
            let e = r - f64::from(v);
            ise += e * e;
            iae += e.abs();
            max_y = max_y.max(v);
            min_y = min_y.min(v);
        }
        let overshoot_pct = if step > 0.0 {
            let past = if r >= start {
                f64::from(max_y) - r
            } else {
                r - f64::from(min_y)
            };
            (100.0 * past / step).max(0.0)
        } else {
            0.0
        };
        let band = 0.02 * step;
        let settling_time = match y.iter().rposition(|&v| (f64::from(v) - r).abs() > band) {
            None => Some(0.0),
            Some(last) if last + 1 < y.len() => Some((last + 1) as f64 * sample_time),
            Some(_) => None,
        };
        let fraction = |v: f32| {
            if step > 0.0 {
                (f64::from(v) - start) / (r - start)
            } else {
                1.0
            }
        };
        let rise_time = match (
            y.iter().position(|&v| fraction(v) >= 0.1),
            y.iter().position(|&v| fraction(v) >= 0.9),
        ) {
            (Some(low), Some(high)) => Some((high.saturating_sub(low)) as f64 * sample_time),
            _ => None,
        };
        Self {
            mse,
            ise,
            iae,
            overshoot_pct,
            settling_time,
            rise_time,
            peak_abs_u: u.iter().fold(0.0f32, |m, v| m.max(v.abs())),
            max_y,
            min_y,
        }
    }

    /// The peak of `y` in the direction of `setpoint` (from rest at 0):
    /// `max y` for a positive setpoint, `−min y` for a negative one.
    pub fn peak(&self, setpoint: f32) -> f32 {
        if setpoint < 0.0 {
            -self.min_y
        } else {
            self.max_y
        }
    }

    /// The stability heuristic ([`crate::stability::heuristic_unstable`])
    /// with `threshold` as its cost bound.
    pub fn heuristic_unstable(&self, setpoint: f32, threshold: f32) -> bool {
        crate::stability::heuristic_unstable(self.mse, self.peak(setpoint), setpoint, threshold)
    }
}

/// One simulated step test.
#[derive(Clone, Debug, PartialEq)]
pub struct Episode {
    /// Setpoint `r`.
    pub setpoint: f32,
    /// Sample time `Δt` (s).
    pub sample_time: f64,
    /// Measured output per sample.
    pub y: Vec<f32>,
    /// Controller output per sample.
    pub u: Vec<f32>,
    /// The supervisor's record: switch sample, running reward.
    pub record: EpisodeRecord,
    /// Gains the episode started with (see [`crate::Outcome::explored`]).
    pub explored: Gains,
    /// Gains in force at the end: the baseline once switched.
    pub implemented: Gains,
    /// SEMANTICS §4 metrics.
    pub metrics: Metrics,
    /// The effort part of its cost ([`crate::Effort`]; 0 without):
    /// the explored gains' noise amplification on the loop's model.
    pub effort: f32,
}

impl Episode {
    /// An episode from its trajectories and the supervisor's record, with
    /// the metrics computed from them ([`Metrics::compute`]; the MSE is the
    /// record's running reward, as host and firmware report it): how the
    /// simulator, a device's answer and a journal's record become the same
    /// episode.
    ///
    /// ```
    /// use sim::{Case, Episode, LoopSetup, Simulator};
    /// let mut sim = Simulator::new(LoopSetup::paper(Case::Two))?;
    /// let e = sim.episode(sim::paper_baseline());
    /// let again = Episode::from_trajectories(
    ///     e.setpoint, e.sample_time, e.y.clone(), e.u.clone(), e.record, e.explored, e.implemented,
    /// );
    /// assert_eq!(again, e);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn from_trajectories(
        setpoint: f32,
        sample_time: f64,
        y: Vec<f32>,
        u: Vec<f32>,
        record: EpisodeRecord,
        explored: Gains,
        implemented: Gains,
    ) -> Self {
        let metrics = Metrics::compute(&y, &u, setpoint, sample_time, record.running_reward);
        Self {
            setpoint,
            sample_time,
            y,
            u,
            record,
            explored,
            implemented,
            metrics,
            effort: 0.0,
        }
    }

    /// The episode with `effort` as the effort part of its cost.
    #[must_use]
    pub fn with_effort(self, effort: f32) -> Self {
        Self { effort, ..self }
    }

    /// What a tuner learns from: the supervisor's running reward (the
    /// episode's MSE, its load part weighed where the objective weighs it)
    /// plus the effort part.
    pub fn cost(&self) -> f32 {
        self.record.running_reward + self.effort
    }

    /// The RL state (SEMANTICS §4): `y`, `u` and `r` at samples `0, i, 2i, …`
    /// with `i = T/10`, concatenated (`n_s = 30`).
    ///
    /// ```
    /// use sim::{Case, LoopSetup, Simulator};
    /// let mut sim = Simulator::new(LoopSetup::paper(Case::Two))?;
    /// let episode = sim.episode(sim::paper_baseline());
    /// let s = episode.rl_state();
    /// assert_eq!(s[1], episode.y[20]);
    /// assert_eq!(s[10 + 9], episode.u[180]);
    /// assert_eq!(s[29], 7.5);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn rl_state(&self) -> [f32; STATE_LEN] {
        let stride = (self.y.len() / STATE_SAMPLES).max(1);
        let mut state = [self.setpoint; STATE_LEN];
        for k in 0..STATE_SAMPLES {
            let n = k * stride;
            state[k] = self.y.get(n).copied().unwrap_or(self.setpoint);
            state[STATE_SAMPLES + k] = self.u.get(n).copied().unwrap_or(0.0);
        }
        state
    }
}
