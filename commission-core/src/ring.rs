//! The last `N` samples of an experiment: what a device sends back.

/// The last `N` `(y, u)` pairs, oldest first when read.
#[derive(Clone, Debug)]
pub struct Ring<const N: usize> {
    y: [f32; N],
    u: [f32; N],
    /// Samples written so far (the next slot is `written % N`).
    written: usize,
}

impl<const N: usize> Ring<N> {
    /// Empty.
    pub const fn new() -> Self {
        Self {
            y: [0.0; N],
            u: [0.0; N],
            written: 0,
        }
    }

    /// Appends a sample, dropping the oldest when full.
    pub fn push(&mut self, y: f32, u: f32) {
        if N == 0 {
            return;
        }
        let slot = self.written.checked_rem(N).unwrap_or(0);
        if let (Some(ys), Some(us)) = (self.y.get_mut(slot), self.u.get_mut(slot)) {
            *ys = y;
            *us = u;
        }
        self.written = self.written.wrapping_add(1);
    }

    /// Samples written so far, dropped ones included.
    pub const fn written(&self) -> usize {
        self.written
    }

    /// Samples held: `min(written, N)`.
    pub const fn len(&self) -> usize {
        if self.written < N { self.written } else { N }
    }

    /// Whether nothing was written.
    pub const fn is_empty(&self) -> bool {
        self.written == 0
    }

    /// The sample written `index`-th (0 = the first ever), if still held.
    pub fn get(&self, index: usize) -> Option<(f32, f32)> {
        if index >= self.written || self.written.wrapping_sub(index) > N || N == 0 {
            return None;
        }
        let slot = index.checked_rem(N)?;
        Some((*self.y.get(slot)?, *self.u.get(slot)?))
    }

    /// The samples held, oldest first.
    pub fn iter(&self) -> impl Iterator<Item = (f32, f32)> + '_ {
        let first = self.written.saturating_sub(N);
        (first..self.written).filter_map(|i| self.get(i))
    }
}

impl<const N: usize> Default for Ring<N> {
    fn default() -> Self {
        Self::new()
    }
}
