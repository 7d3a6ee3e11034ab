//! A generator the tests can seed (SplitMix64): no dependency, the same
//! values every run, and f32 bit patterns of every kind.

// Each test crate that includes this module uses a part of it.
#![allow(dead_code)]

pub(crate) struct SplitMix(pub(crate) u64);

impl SplitMix {
    pub(crate) fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Any f32 bit pattern: NaNs, infinities, subnormals and extremes included.
    pub(crate) fn bits(&mut self) -> f32 {
        f32::from_bits((self.next() >> 32) as u32)
    }

    /// A uniform f32 in `[0, 1)`.
    pub(crate) fn unit(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// A finite f32 ≥ 0: a random bit pattern half of the time, an ordinary
    /// value the other half.
    pub(crate) fn gain(&mut self) -> f32 {
        let value = if self.next() & 1 == 0 {
            self.bits().abs()
        } else {
            self.unit() * 16.0
        };
        if value.is_finite() { value } else { f32::MAX }
    }

    /// A finite f32 of any sign.
    pub(crate) fn finite(&mut self) -> f32 {
        let value = self.bits();
        if value.is_finite() { value } else { 0.0 }
    }
}
