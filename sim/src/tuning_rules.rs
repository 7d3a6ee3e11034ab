//! Classical PID tuning rules for SOPDT plants (the paper's Table 3, plus
//! Ziegler–Nichols and SIMC).

use crate::PlantModel;
use pid_core::{ConfigError, Gains};

/// `K e^(−θ s)/(τ s + 1)²`: the critically damped SOPDT the rules take.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sopdt {
    /// Static gain `K`.
    pub gain: f64,
    /// Time constant `τ` of the double pole.
    pub tau: f64,
    /// Dead time `θ`.
    pub dead_time: f64,
}

impl Sopdt {
    /// From a stable second-order model without zeros, `K/(a2 s² + a1 s + a0)`,
    /// with `τ = √(a2/a0)`; `None` for any other model.
    /// The rules assume a double pole (`a1 = 2√a2`); for another damping
    /// `τ = √a2` is the natural time scale they are applied with.
    pub fn from_model(model: &PlantModel) -> Option<Self> {
        let den = model.denominator();
        // Second order, no zeros, both poles stable and away from s = 0.
        if den.len() != 3 || model.numerator().len() != 1 || !den.iter().all(|&c| c > 0.0) {
            return None;
        }
        let tau = (den[0] / den[2]).sqrt();
        Some(Self {
            gain: model.static_gain(),
            tau,
            dead_time: model.dead_time(),
        })
    }

    /// IMC-PID on the FOPDT fit `Km = K, τm = 1.641τ, Dm = 0.505τ + θ`,
    /// `λ = max(0.25 Dm, 0.2 τm)`. The paper: `[3.08, 14.47, 3.55]`.
    pub fn imc_pid(&self) -> [f64; 3] {
        let km = self.gain;
        let tm = 1.641 * self.tau;
        let dm = 0.505 * self.tau + self.dead_time;
        let lambda = (0.25 * dm).max(0.2 * tm);
        [
            (2.0 * tm + dm) / (2.0 * km * (lambda + dm)),
            tm + dm / 2.0,
            tm * dm / (2.0 * tm + dm),
        ]
    }

    /// IMC-Maclaurin, `λ = max(0.25θ, 0.2τ)`. The paper: `[2.87, 12.92, 3.99]`.
    pub fn imc_mac(&self) -> [f64; 3] {
        let (k, tau, theta) = (self.gain, self.tau, self.dead_time);
        let lambda = (0.25 * theta).max(0.2 * tau);
        let ti =
            2.0 * tau - (2.0 * lambda * lambda - theta * theta) / (2.0 * (2.0 * lambda + theta));
        [
            ti / (k * (2.0 * lambda + theta)),
            ti,
            ti - 2.0 * tau + (tau * tau - theta.powi(3) / (6.0 * (2.0 * lambda + theta))) / ti,
        ]
    }

    /// Closed-loop specified: `Kp = τ/(2Kθ)`, `τI = τD = τ`. The paper:
    /// `[0.833, 5, 5]`.
    pub fn closed_loop_specified(&self) -> [f64; 3] {
        [
            self.tau / (2.0 * self.gain * self.dead_time),
            self.tau,
            self.tau,
        ]
    }

    /// Ziegler–Nichols ultimate-cycle PID (`0.6 Ku, Pu/2, Pu/8`), with the
    /// ultimate point of the continuous model found by bisection on the
    /// phase `−ωθ − 2 atan(ωτ) = −π`.
    pub fn ziegler_nichols(&self) -> [f64; 3] {
        let phase = |w: f64| -w * self.dead_time - 2.0 * (w * self.tau).atan();
        let (mut lo, mut hi) = (1e-9, std::f64::consts::PI / self.dead_time.max(1e-9));
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if phase(mid) > -std::f64::consts::PI {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let w = 0.5 * (lo + hi);
        let ku = (1.0 + (w * self.tau).powi(2)) / self.gain;
        let pu = 2.0 * std::f64::consts::PI / w;
        [0.6 * ku, pu / 2.0, pu / 8.0]
    }

    /// Skogestad's SIMC for SOPDT with `τc = θ`, series form
    /// `Kc = τ/(K(τc+θ))`, `τI = min(τ, 4(τc+θ))`, `τD = τ`, converted to
    /// the ideal form the core runs.
    pub fn simc(&self) -> [f64; 3] {
        let tc = self.dead_time;
        let kc = self.tau / (self.gain * (tc + self.dead_time));
        let ti = self.tau.min(4.0 * (tc + self.dead_time));
        let td = self.tau;
        [kc * (1.0 + td / ti), ti + td, ti * td / (ti + td)]
    }
}

/// The tuning rules by name, in the order they are reported.
pub const RULE_NAMES: [&str; 5] = [
    "imc_pid",
    "imc_mac",
    "closed_loop_specified",
    "ziegler_nichols",
    "simc",
];

/// Every rule's gains for `plant` as computed, `[Kp, τI, τD]` in the order
/// of [`RULE_NAMES`], before any check: a degenerate plant can give a rule
/// non-finite or negative values (and only that rule).
pub fn classical_rule_values(plant: &Sopdt) -> [(&'static str, [f64; 3]); 5] {
    let all = [
        plant.imc_pid(),
        plant.imc_mac(),
        plant.closed_loop_specified(),
        plant.ziegler_nichols(),
        plant.simc(),
    ];
    core::array::from_fn(|i| (RULE_NAMES[i], all[i]))
}

/// Every rule's gains for `plant`, in the order of [`RULE_NAMES`].
///
/// # Errors
/// A rule gives non-finite or negative gains (a degenerate plant).
pub fn classical_rules(plant: &Sopdt) -> Result<Vec<(&'static str, Gains)>, ConfigError> {
    classical_rule_values(plant)
        .into_iter()
        .map(|(name, [kp, ti, td])| Ok((name, Gains::new(kp as f32, ti as f32, td as f32)?)))
        .collect()
}
