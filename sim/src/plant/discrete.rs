//! Stepping a discretised plant: `no_std`, no allocation.

use core::fmt;
use pid_core::Lane;

/// A plant's discrete state-space model could not be built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlantError {
    /// A matrix or vector entry is NaN or infinite.
    NonFinite,
    /// The delay exceeds the plant's capacity `D`.
    DelayTooLong {
        /// Delay asked for, in samples.
        delay: usize,
        /// Capacity of the delay line.
        capacity: usize,
    },
    /// The model's order exceeds the plant's capacity `N`.
    OrderTooHigh {
        /// Order of the model.
        order: usize,
        /// Capacity `N`.
        capacity: usize,
    },
}

impl fmt::Display for PlantError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NonFinite => f.write_str("plant matrices must be finite"),
            Self::DelayTooLong { delay, capacity } => {
                write!(
                    f,
                    "delay of {delay} samples exceeds the delay line's {capacity}"
                )
            }
            Self::OrderTooHigh { order, capacity } => {
                write!(f, "plant order {order} exceeds the supported {capacity}")
            }
        }
    }
}

impl core::error::Error for PlantError {}

/// What the step-test loop drives: a plant that shows an output each sample
/// and advances one sample with an input. Signals are of type `L` ([`Lane`]):
/// `f32` for one plant, SIMD lanes for several in lockstep.
pub trait Plant<L: Lane = f32> {
    /// Output `y_n` at the current sample.
    fn output(&self) -> L;
    /// Advances one sample with input `u_n`.
    fn step(&mut self, input: L);
    /// Back to rest: state 0, delay line full of `u = 0`.
    fn reset(&mut self);
}

/// `x_{n+1} = A x_n + B u_{n−d}`, `y_n = C x_n`: a strictly proper plant of
/// order up to `N` with an input delay of `d ≤ D` whole samples, in f32.
///
/// A model of lower order than `N` is padded with states that have zero
/// rows and columns, which stay at zero and change nothing. The delay line's
/// capacity `D` is a power of two (checked at compile time) so that the ring
/// index wraps with a mask: no branch on the hot path, and a delay of 0 needs
/// no special case. Delays up to `D − 1` fit.
///
/// The signals are of type `L` ([`Lane`]): `f32` for one plant, or SIMD
/// lanes for as many copies of it in lockstep, each fed its own input (the
/// stability map's batches). The matrices are shared, and each lane computes
/// what the `f32` plant computes, operation for operation.
///
/// ```
/// use sim::{DiscretePlant, Plant};
/// // y_{n+1} = 0.5 y_n + 0.5 u_{n-2}
/// let mut plant = DiscretePlant::<1, 4>::new([[0.5]], [0.5], [1.0], 2)?;
/// for _ in 0..3 { plant.step(1.0); }
/// assert_eq!(plant.output(), 0.5); // the first input arrived after 2 samples
/// # Ok::<(), sim::PlantError>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct DiscretePlant<const N: usize, const D: usize, L = f32> {
    a: [[f32; N]; N],
    b: [f32; N],
    c: [f32; N],
    state: [L; N],
    delay_line: [L; D],
    delay: usize,
    head: usize,
}

impl<const N: usize, const D: usize, L: Lane> DiscretePlant<N, D, L> {
    const MASK: usize = {
        assert!(
            D.is_power_of_two(),
            "delay-line capacity must be a power of two"
        );
        D - 1
    };
}

impl<const N: usize, const D: usize, L: Lane> DiscretePlant<N, D, L> {
    /// A plant at rest (state 0, delay line full of `u = 0`).
    ///
    /// # Errors
    /// [`PlantError::NonFinite`] or [`PlantError::DelayTooLong`].
    pub fn new(
        a: [[f32; N]; N],
        b: [f32; N],
        c: [f32; N],
        delay: usize,
    ) -> Result<Self, PlantError> {
        let finite = a
            .iter()
            .flatten()
            .chain(&b)
            .chain(&c)
            .all(|v| v.is_finite());
        if !finite {
            return Err(PlantError::NonFinite);
        }
        if delay > Self::MASK {
            return Err(PlantError::DelayTooLong {
                delay,
                capacity: Self::MASK,
            });
        }
        Ok(Self {
            a,
            b,
            c,
            state: [L::splat(0.0); N],
            delay_line: [L::splat(0.0); D],
            delay,
            head: 0,
        })
    }

    /// `A`, `B` and `C`, e.g. to embed a host-discretised plant in firmware
    /// as constants.
    pub const fn matrices(&self) -> (&[[f32; N]; N], &[f32; N], &[f32; N]) {
        (&self.a, &self.b, &self.c)
    }

    /// Input delay `d` in samples.
    pub const fn delay(&self) -> usize {
        self.delay
    }
}

impl<const N: usize, const D: usize, L: Lane> Plant<L> for DiscretePlant<N, D, L> {
    /// `y_n = C x_n`.
    #[inline]
    fn output(&self) -> L {
        weighted_sum(L::splat(0.0), &self.c, &self.state)
    }

    /// The state moves with `u_{n−d}`.
    #[inline]
    fn step(&mut self, input: L) {
        let delayed = delay_line_push(
            &mut self.delay_line,
            &mut self.head,
            Self::MASK,
            self.delay,
            input,
        );
        let mut next = [L::splat(0.0); N];
        for ((row, &b), out) in self.a.iter().zip(&self.b).zip(&mut next) {
            *out = weighted_sum(L::splat(b) * delayed, row, &self.state);
        }
        self.state = next;
    }

    fn reset(&mut self) {
        self.state = [L::splat(0.0); N];
        self.delay_line = [L::splat(0.0); D];
        self.head = 0;
    }
}

/// `start + Σ wᵢ·xᵢ`: a plant's output (`start` 0, `w` = `C`), or one row of
/// its state update (`start` = `bᵢ·u`, `w` = a row of `A`). Shared by every
/// plant so that they agree to the bit.
#[inline]
pub(super) fn weighted_sum<L: Lane>(start: L, weights: &[f32], values: &[L]) -> L {
    weights
        .iter()
        .zip(values)
        .fold(start, |acc, (&w, &x)| acc + L::splat(w) * x)
}

/// Writes `input` at `head` of the ring `line` (`mask` = its length − 1, a
/// power of two), advances `head`, and returns the input `delay` samples
/// before (`input` itself when `delay` = 0). Both indices are masked, so
/// they are in bounds whenever `line.len() = mask + 1`.
#[inline]
pub(super) fn delay_line_push<L: Lane>(
    line: &mut [L],
    head: &mut usize,
    mask: usize,
    delay: usize,
    input: L,
) -> L {
    if let Some(slot) = line.get_mut(*head & mask) {
        *slot = input;
    }
    let behind = head.wrapping_sub(delay) & mask;
    let delayed = line.get(behind).copied().unwrap_or(input);
    *head = head.wrapping_add(1) & mask;
    delayed
}
