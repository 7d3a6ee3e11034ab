// The combined rule of `table-combined.bin` (its rule block): the any-rule
// image's configuration is a constant, checked at compile time, and the host
// test (`tests/firmware.rs`) includes this file to check that it is the
// table's rule. Plain items only, so that it can be `include!`d.

/// The trajectory's budget fractions, as f32 bit patterns.
pub(crate) const TRAJECTORY_BITS: [u32; 16] = [
    0x3ea1_e3f0,
    0x3ede_296e,
    0x3f2e_06f9,
    0x3f43_f79a,
    0x3f4d_b258,
    0x3f56_bf53,
    0x3f60_d79c,
    0x3f6a_4bd1,
    0x3f6f_5ef0,
    0x3f72_f47c,
    0x3f76_4d2a,
    0x3f79_e219,
    0x3f7c_318c,
    0x3f7d_9889,
    0x3f7e_ad03,
    0x3f80_0000,
];

/// The divergence detector's rises, decay and floor.
pub(crate) const DIVERGENCE: (u8, f32, f32) = (4, 0.9, 0.1);

/// The fractions as f32.
pub(crate) const fn trajectory() -> [f32; 16] {
    let mut fractions = [0.0; 16];
    let mut k = 0;
    while k < 16 {
        fractions[k] = f32::from_bits(TRAJECTORY_BITS[k]);
        k += 1;
    }
    fractions
}
