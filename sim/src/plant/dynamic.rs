//! The host's plant: any order, any delay, sized at run time.

use super::discrete::{delay_line_push, weighted_sum};
use super::{Plant, PlantError};
use pid_core::Lane;

/// `x_{n+1} = A x_n + B u_{n−d}`, `y_n = C x_n` in f32, like
/// [`super::DiscretePlant`] but sized when it is built: no compile-time cap
/// on the order or the delay (a delay of 10 000 samples is a 16 384-slot
/// ring). Each sample computes what [`super::DiscretePlant`] computes, in
/// the same order, so both give the same bits for the same model (tested).
///
/// ```
/// use sim::{DynamicPlant, Plant};
/// // y_{n+1} = 0.5 y_n + 0.5 u_{n-1000}
/// let mut plant = DynamicPlant::<f32>::new(vec![0.5], vec![0.5], vec![1.0], 1000)?;
/// for _ in 0..1001 { plant.step(1.0); }
/// assert_eq!(plant.output(), 0.5);
/// # Ok::<(), sim::PlantError>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct DynamicPlant<L = f32> {
    /// `A`, row by row.
    a: Vec<f32>,
    b: Vec<f32>,
    c: Vec<f32>,
    state: Vec<L>,
    next: Vec<L>,
    delay_line: Vec<L>,
    mask: usize,
    delay: usize,
    head: usize,
}

impl<L: Lane> DynamicPlant<L> {
    /// A plant at rest from `A` (row-major, `n × n`), `B`, `C` and the
    /// delay `d`.
    ///
    /// # Errors
    /// [`PlantError::NonFinite`]; [`PlantError::OrderTooHigh`] when the
    /// lengths do not agree (`capacity` is then `B`'s length).
    pub fn new(a: Vec<f32>, b: Vec<f32>, c: Vec<f32>, delay: usize) -> Result<Self, PlantError> {
        let n = b.len();
        if n == 0 || c.len() != n || a.len() != n * n {
            return Err(PlantError::OrderTooHigh {
                order: c.len().max(a.len().isqrt()),
                capacity: n,
            });
        }
        if !a.iter().chain(&b).chain(&c).all(|v| v.is_finite()) {
            return Err(PlantError::NonFinite);
        }
        let capacity = (delay + 1).next_power_of_two();
        Ok(Self {
            a,
            b,
            c,
            state: vec![L::splat(0.0); n],
            next: vec![L::splat(0.0); n],
            delay_line: vec![L::splat(0.0); capacity],
            mask: capacity - 1,
            delay,
            head: 0,
        })
    }

    /// The same plant with signals of another lane type, at rest.
    pub fn with_lanes<M: Lane>(&self) -> DynamicPlant<M> {
        DynamicPlant {
            a: self.a.clone(),
            b: self.b.clone(),
            c: self.c.clone(),
            state: vec![M::splat(0.0); self.b.len()],
            next: vec![M::splat(0.0); self.b.len()],
            delay_line: vec![M::splat(0.0); self.delay_line.len()],
            mask: self.mask,
            delay: self.delay,
            head: 0,
        }
    }

    /// Order `n`.
    pub fn order(&self) -> usize {
        self.b.len()
    }

    /// Input delay `d` in samples.
    pub fn delay(&self) -> usize {
        self.delay
    }
}

impl<L: Lane> Plant<L> for DynamicPlant<L> {
    #[inline]
    fn output(&self) -> L {
        weighted_sum(L::splat(0.0), &self.c, &self.state)
    }

    #[inline]
    fn step(&mut self, input: L) {
        let delayed = delay_line_push(
            &mut self.delay_line,
            &mut self.head,
            self.mask,
            self.delay,
            input,
        );
        let n = self.b.len();
        for ((row, &b), out) in self.a.chunks_exact(n).zip(&self.b).zip(&mut self.next) {
            *out = weighted_sum(L::splat(b) * delayed, row, &self.state);
        }
        std::mem::swap(&mut self.state, &mut self.next);
    }

    fn reset(&mut self) {
        self.state.fill(L::splat(0.0));
        self.delay_line.fill(L::splat(0.0));
        self.head = 0;
    }
}
