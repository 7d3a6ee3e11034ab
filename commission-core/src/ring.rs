//! An experiment's record: the last samples, kept in buffers the caller
//! lends (a device's episode buffers), so an experiment adds no RAM of its
//! own beyond its state.

/// The last `capacity` `(y, u)` pairs in two borrowed buffers, oldest
/// first when read.
#[derive(Debug)]
pub struct Ring<'a> {
    y: &'a mut [f32],
    u: &'a mut [f32],
    /// Samples written so far (the next slot is `written % capacity`).
    written: usize,
}

impl<'a> Ring<'a> {
    /// An empty record over `y` and `u`; its capacity is the shorter's
    /// length.
    pub fn new(y: &'a mut [f32], u: &'a mut [f32]) -> Self {
        Self { y, u, written: 0 }
    }

    /// Samples it holds at most.
    pub fn capacity(&self) -> usize {
        self.y.len().min(self.u.len())
    }

    /// Appends a sample, dropping the oldest when full.
    pub fn push(&mut self, y: f32, u: f32) {
        let Some(slot) = self.written.checked_rem(self.capacity()) else {
            return;
        };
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

    /// Samples held: `min(written, capacity)`.
    pub fn len(&self) -> usize {
        self.written.min(self.capacity())
    }

    /// Whether nothing was written.
    pub const fn is_empty(&self) -> bool {
        self.written == 0
    }

    /// The sample written `index`-th (0 = the first ever), if still held.
    pub fn get(&self, index: usize) -> Option<(f32, f32)> {
        let capacity = self.capacity();
        if index >= self.written || self.written.wrapping_sub(index) > capacity {
            return None;
        }
        let slot = index.checked_rem(capacity)?;
        Some((*self.y.get(slot)?, *self.u.get(slot)?))
    }

    /// The samples held, oldest first.
    pub fn iter(&self) -> impl Iterator<Item = (f32, f32)> + '_ {
        let first = self.written.saturating_sub(self.capacity());
        (first..self.written).filter_map(|i| self.get(i))
    }
}
