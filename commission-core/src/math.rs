//! The relay's few transcendental functions, written out.
//!
//! Hand-written rather than `libm`'s because they are much smaller in the
//! device's image: `libm`'s `sincosf`, `atan2f`, `logf`, `expf`, `hypotf`
//! and `sqrtf` took 2.4 KB of the Cortex-M4 episode server's flash, and the
//! soft `f64` arithmetic their `f32` routines widen to another 2.5 KB
//! (docs/BENCHMARKS.md, "The episode server"). Each needs only the range
//! the relay gives it, and is accurate there to a few `f32` ulps (the
//! tests below hold them to `std`'s `f64` functions).

use core::f32::consts::{FRAC_PI_2, FRAC_PI_6, PI};

/// `√x` for finite `x ≥ 0` (NaN otherwise), to about an ulp: the inverse
/// square root's bit-level first guess and three Newton steps, each of
/// which squares its relative error (1.7e-3, 4.5e-6, then f32's own).
pub(crate) fn sqrt(x: f32) -> f32 {
    if !(x.is_finite() && x >= 0.0) {
        return f32::NAN;
    }
    if x == 0.0 {
        return 0.0;
    }
    // The first guess of 1/√x from the exponent bits (both operands are
    // far from overflow: `x` is positive and finite).
    let mut y = f32::from_bits(0x5f37_59df_u32.wrapping_sub(x.to_bits() >> 1));
    for _ in 0..3 {
        y *= 1.5 - 0.5 * x * y * y;
    }
    x * y
}

/// `(sin x, cos x)` for `|x| ≤ π`: the series at `x/4` (its first omitted
/// terms below 2e-9) and two doublings.
pub(crate) fn sin_cos(x: f32) -> (f32, f32) {
    let q = 0.25 * x;
    let q2 = q * q;
    let mut s = q * (1.0 - q2 / 6.0 * (1.0 - q2 / 20.0 * (1.0 - q2 / 42.0 * (1.0 - q2 / 72.0))));
    let mut c = 1.0 - q2 / 2.0 * (1.0 - q2 / 12.0 * (1.0 - q2 / 30.0 * (1.0 - q2 / 56.0)));
    for _ in 0..2 {
        (s, c) = (2.0 * s * c, (c - s) * (c + s));
    }
    (s, c)
}

/// `atan(t)` for `0 ≤ t ≤ 1`: moved below `tan(π/12)` by `atan t = π/6 +
/// atan((√3 t − 1)/(√3 + t))` when it is above, then the series to `t⁹`
/// (its first omitted term below 5e-8).
fn atan_unit(t: f32) -> f32 {
    const SQRT_3: f32 = 1.732_050_8;
    const TAN_PI_12: f32 = 0.267_949_2;
    let (offset, t) = if t > TAN_PI_12 {
        (FRAC_PI_6, (SQRT_3 * t - 1.0) / (SQRT_3 + t))
    } else {
        (0.0, t)
    };
    let t2 = t * t;
    offset + t * (1.0 - t2 * (1.0 / 3.0 - t2 * (1.0 / 5.0 - t2 * (1.0 / 7.0 - t2 / 9.0))))
}

/// The angle of `x + iy` in `(−π, π]` (0 for the origin).
pub(crate) fn atan2(y: f32, x: f32) -> f32 {
    let (ax, ay) = (x.abs(), y.abs());
    if ax == 0.0 && ay == 0.0 {
        return 0.0;
    }
    // The first octant, then back by symmetry.
    let a = if ay <= ax {
        atan_unit(ay / ax)
    } else {
        FRAC_PI_2 - atan_unit(ax / ay)
    };
    let a = if x < 0.0 { PI - a } else { a };
    if y < 0.0 { -a } else { a }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;

    #[test]
    fn sqrt_is_f32_exact_to_an_ulp_or_two() {
        let mut x = 1e-30f32;
        while x < 1e30 {
            for v in [x, x * 1.37, x * 2.9] {
                let exact = f64::from(v).sqrt();
                let rel = ((f64::from(sqrt(v)) - exact) / exact).abs();
                assert!(rel < 3e-7, "{v}: {rel}");
            }
            x *= 10.0;
        }
        assert_eq!(sqrt(0.0), 0.0);
        assert!(sqrt(-1.0).is_nan() && sqrt(f32::INFINITY).is_nan() && sqrt(f32::NAN).is_nan());
    }

    #[test]
    fn sin_cos_agree_with_f64_over_a_half_turn_either_way() {
        for k in -2000..=2000 {
            let x = PI * k as f32 / 2000.0;
            let (s, c) = sin_cos(x);
            let x = f64::from(x);
            assert!((f64::from(s) - x.sin()).abs() < 1e-6, "sin {x}");
            assert!((f64::from(c) - x.cos()).abs() < 1e-6, "cos {x}");
        }
    }

    #[test]
    fn atan2_agrees_with_f64_all_round() {
        for k in 0..3600 {
            let a = f64::from(k) * std::f64::consts::TAU / 3600.0;
            for r in [1e-20, 0.3, 1.0, 7e3, 1e25] {
                let (y, x) = ((r * a.sin()) as f32, (r * a.cos()) as f32);
                let exact = f64::from(y).atan2(f64::from(x));
                let got = f64::from(atan2(y, x));
                let apart = (got - exact).abs();
                // −π and π are the same angle.
                let apart = apart.min((apart - std::f64::consts::TAU).abs());
                assert!(apart < 1e-6, "{y} {x}: {got} against {exact}");
            }
        }
        assert_eq!(atan2(0.0, 0.0), 0.0);
    }
}
