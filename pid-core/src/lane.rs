//! The number type the control law runs on: `f32` on a microcontroller, or
//! a SIMD vector of `f32` lanes on a host that runs many loops in lockstep
//! (a stability map: one grid point per lane). One law, written once
//! against [`Lane`], serves both; each lane computes exactly what `f32`
//! would, operation for operation.

use core::ops::{Add, BitAnd, BitOr, Mul, Not, Sub};

/// `f32` arithmetic, lane by lane, with masks for the law's decisions.
///
/// Implementations must be exact IEEE 754 binary32 per lane (no fused
/// multiply-add, no flush-to-zero), so that a lane gives the bits `f32`
/// gives.
///
/// ```
/// use pid_core::Lane;
/// fn clamp_below<L: Lane>(value: L, max: f32) -> L {
///     L::select(value.gt(L::splat(max)), L::splat(max), value)
/// }
/// assert_eq!(clamp_below(3.0f32, 2.0), 2.0);
/// ```
pub trait Lane: Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> {
    /// One truth value per lane.
    type Mask: Copy
        + BitAnd<Output = Self::Mask>
        + BitOr<Output = Self::Mask>
        + Not<Output = Self::Mask>;
    /// Number of lanes.
    const LANES: usize;
    /// The same value in every lane.
    fn splat(value: f32) -> Self;
    /// The same truth value in every lane.
    fn splat_mask(value: bool) -> Self::Mask;
    /// Lane `i` from `lane(i)`.
    fn from_fn(lane: impl FnMut(usize) -> f32) -> Self;
    /// Lane `i` (0 beyond the last lane).
    fn lane(self, i: usize) -> f32;
    /// `self > other`, lane by lane (false where either is NaN).
    fn gt(self, other: Self) -> Self::Mask;
    /// `self < other`, lane by lane (false where either is NaN).
    fn lt(self, other: Self) -> Self::Mask;
    /// Finite, lane by lane.
    fn is_finite(self) -> Self::Mask;
    /// `if_true` where `mask` is set, else `if_false`.
    fn select(mask: Self::Mask, if_true: Self, if_false: Self) -> Self;
    /// Whether any lane of `mask` is set.
    fn any(mask: Self::Mask) -> bool;
}

impl Lane for f32 {
    type Mask = bool;
    const LANES: usize = 1;

    #[inline(always)]
    fn splat(value: f32) -> Self {
        value
    }

    #[inline(always)]
    fn splat_mask(value: bool) -> bool {
        value
    }

    #[inline(always)]
    fn from_fn(mut lane: impl FnMut(usize) -> f32) -> Self {
        lane(0)
    }

    #[inline(always)]
    fn lane(self, i: usize) -> f32 {
        if i == 0 { self } else { 0.0 }
    }

    #[inline(always)]
    fn gt(self, other: Self) -> bool {
        self > other
    }

    #[inline(always)]
    fn lt(self, other: Self) -> bool {
        self < other
    }

    #[inline(always)]
    fn is_finite(self) -> bool {
        f32::is_finite(self)
    }

    #[inline(always)]
    fn select(mask: bool, if_true: Self, if_false: Self) -> Self {
        if mask { if_true } else { if_false }
    }

    #[inline(always)]
    fn any(mask: bool) -> bool {
        mask
    }
}
