//! Eight closed loops in lockstep, one per SIMD lane: how the stability map
//! runs its 195 075 episodes. Each lane runs the core's own law
//! ([`pid_core::PidLanes`]) and the same plant arithmetic as one
//! [`crate::Simulator`] episode, so a lane's MSE and `max y` are the bits
//! the scalar episode gives (tested in `tests/lanes.rs`).

use crate::{LoadDisturbance, Plant, StepTest};
use core::ops::{Add, Mul, Sub};
use pid_core::{Lane, PidLanes};
use wide::f32x8;

/// Eight `f32` lanes (AVX where the target has it, two SSE halves where
/// not), exact IEEE per lane: `wide` issues no fused multiply-add.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct F32x8(f32x8);

impl F32x8 {
    /// The lanes as an array.
    pub fn to_array(self) -> [f32; 8] {
        self.0.to_array()
    }
}

impl Add for F32x8 {
    type Output = Self;
    #[inline(always)]
    fn add(self, rhs: Self) -> Self {
        Self(self.0 + rhs.0)
    }
}

impl Sub for F32x8 {
    type Output = Self;
    #[inline(always)]
    fn sub(self, rhs: Self) -> Self {
        Self(self.0 - rhs.0)
    }
}

impl Mul for F32x8 {
    type Output = Self;
    #[inline(always)]
    fn mul(self, rhs: Self) -> Self {
        Self(self.0 * rhs.0)
    }
}

impl Lane for F32x8 {
    /// All bits set in a true lane, as the compare instructions give.
    type Mask = f32x8;
    const LANES: usize = 8;

    #[inline(always)]
    fn splat(value: f32) -> Self {
        Self(f32x8::splat(value))
    }

    #[inline(always)]
    fn splat_mask(value: bool) -> f32x8 {
        if value { !f32x8::ZERO } else { f32x8::ZERO }
    }

    #[inline(always)]
    fn from_fn(lane: impl FnMut(usize) -> f32) -> Self {
        Self(f32x8::new(core::array::from_fn(lane)))
    }

    #[inline(always)]
    fn lane(self, i: usize) -> f32 {
        self.0.to_array().get(i).copied().unwrap_or(0.0)
    }

    #[inline(always)]
    fn gt(self, other: Self) -> f32x8 {
        self.0.simd_gt(other.0)
    }

    #[inline(always)]
    fn lt(self, other: Self) -> f32x8 {
        self.0.simd_lt(other.0)
    }

    #[inline(always)]
    fn is_finite(self) -> f32x8 {
        self.0.is_finite()
    }

    #[inline(always)]
    fn select(mask: f32x8, if_true: Self, if_false: Self) -> Self {
        Self(mask.bitselect(if_true.0, if_false.0))
    }

    #[inline(always)]
    fn any(mask: f32x8) -> bool {
        mask.any()
    }
}

/// What a batch of episodes gives per lane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LaneOutcome {
    /// The episode's MSE: `RR` accumulated as the supervisor does,
    /// `Σ e²·(1/T)` over the finite samples.
    pub mse: f32,
    /// The peak of `y` in the step's direction ([`crate::Outcome::peak`]).
    pub peak: f32,
}

/// [`crate::run_step_test`] for `L::LANES` loops at once, supervisor off:
/// per sample `y_n` is measured, the law runs, `RR` and the peak move on, the
/// plant advances with `u_n` (plus the disturbance).
pub(crate) fn run_step_tests<L: Lane, P: Plant<L>>(
    plant: &mut P,
    controller: &mut PidLanes<'_, L>,
    test: StepTest,
    disturbance: Option<LoadDisturbance>,
) -> (L, L) {
    plant.reset();
    let (load_from, load, late_weight) =
        disturbance.map_or((u32::MAX, 0.0, 1.0), |d| (d.start, d.magnitude, d.weight));
    let setpoint = L::splat(test.setpoint);
    #[allow(clippy::cast_precision_loss)] // T ≤ 2^24 in any real episode
    let inverse_len = L::splat(1.0 / test.samples as f32);
    let mut running_reward = L::splat(0.0);
    let toward = L::splat(if test.setpoint < 0.0 { -1.0 } else { 1.0 });
    let mut peak = L::splat(f32::NEG_INFINITY);
    for n in 0..test.samples {
        // `+ 0`: the scalar loop adds its (zero) noise; the same operation
        // keeps a −0 measurement's bits the same here.
        let measured = plant.output() + L::splat(0.0);
        let update = controller.update(setpoint, measured);
        let error = setpoint - measured;
        // As the supervisor weighs it: `(e²·w)·(1/T)`, `w = 1` to the bit
        // before the load.
        let weight = L::splat(if n >= load_from { late_weight } else { 1.0 });
        running_reward = L::select(
            update.faulted,
            running_reward,
            running_reward + error * error * weight * inverse_len,
        );
        let toward_y = toward * measured;
        peak = L::select(toward_y.gt(peak), toward_y, peak);
        let u = update.output;
        plant.step(if n >= load_from {
            u + L::splat(load)
        } else {
            u
        });
    }
    (running_reward, peak)
}
