//! A settled relay oscillation in a record, measured by its fundamental.

use crate::Abort;

/// Consecutive periods that must agree before the oscillation counts as
/// settled; the last [`MEASURED_PERIODS`] of them are measured, and the
/// period before them is not counted (from rest, it carries the transient).
const AGREEING_PERIODS: usize = 3;
/// Periods the fundamental is read over.
pub const MEASURED_PERIODS: u32 = 2;
/// How far agreeing periods may differ: this fraction of a period plus one
/// sample (a sampled relay's switches fall on samples).
const PERIOD_TOLERANCE: f32 = 0.05;
/// How far agreeing peak-to-peak amplitudes may differ, as a fraction.
const AMPLITUDE_TOLERANCE: f32 = 0.1;

/// One settled oscillation of a relay's record: `G(jω)` at its own
/// frequency, from the fundamental of `y` and `u` over its last two
/// periods.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Oscillation {
    /// Its frequency (rad/sample).
    pub omega: f32,
    /// The phase of `Y₁/U₁` (rad, in `(−2π, 0]`; of `−Y₁/U₁` for a
    /// reverse-acting process).
    pub phase: f32,
    /// `|U₁|/|Y₁|`: the proportional gain that would close the loop there.
    pub gain: f32,
    /// The lead the relay ran with.
    pub lead: f32,
    /// The measurement's half peak-to-peak over the two periods.
    pub amplitude: f32,
    /// Where the two periods begin in the record.
    pub window_start: u32,
    /// Their length in samples.
    pub window_len: u32,
    /// The apparent dead time, in samples: the mean over the window's
    /// switches of the samples from the switch to the measurement's turn
    /// (before it, `y` still moves the old way). A first-order lag with a
    /// dead time of `d` samples turns `d` samples after; higher orders
    /// later, so it bounds their dead time from above.
    pub dead_time_samples: f32,
    /// The sample of the record by which the oscillation had first
    /// settled (the end of the earliest agreeing periods): how long a run
    /// from rest needs, which the host sizes the next run by.
    pub settled_by: u32,
}

/// `phase` moved by whole turns into `(top − turn, top]`.
fn wrap_below(mut phase: f32, top: f32, turn: f32) -> f32 {
    // Bounded: atan2 differences lie within two turns of `top`.
    for _ in 0..4 {
        if phase > top {
            phase -= turn;
        } else if phase <= top - turn {
            phase += turn;
        }
    }
    phase
}

impl Oscillation {
    /// The latest settled oscillation in a relay's record `(y, u)` (oldest
    /// first) that ran with `lead`.
    ///
    /// # Errors
    /// [`Abort::NotSettled`]: no three consecutive periods after the first
    /// that agree, in overlapping pairs, in length and in peak-to-peak;
    /// [`Abort::RecordTooShort`]: too few periods, and they are too long
    /// for the record to hold four.
    pub fn measure(y: &[f32], u: &[f32], lead: f32, reverse: bool) -> Result<Self, Abort> {
        let len = y.len().min(u.len());
        // Forwards through the record: the last five switches up (u
        // rises), newest last, and the peak-to-peak of y over the periods
        // ending at the last three (the switch's own sample included); the
        // first of the five only starts a period that is not counted (from
        // rest, the transient's). The latest window whose periods agree is
        // measured: noise can unsettle the very last ones.
        let mut ups = [0usize; AGREEING_PERIODS + 2];
        let mut spans = [0.0f32; AGREEING_PERIODS];
        let (mut found, mut max, mut min) = (0usize, f32::NEG_INFINITY, f32::INFINITY);
        let (mut settled, mut first_settled) = (None, None);
        for (k, pair) in u.get(..len).unwrap_or(&[]).windows(2).enumerate() {
            // The sample `pair` ends at.
            let k = k.saturating_add(1);
            let (Some(&before), Some(&after), Some(&yk)) = (pair.first(), pair.get(1), y.get(k))
            else {
                continue;
            };
            max = max.max(yk);
            min = min.min(yk);
            if after <= before {
                continue;
            }
            let [_, a, b, c, d] = ups;
            ups = [a, b, c, d, k];
            let [_, s2, s3] = spans;
            spans = [s2, s3, max - min];
            (max, min) = (f32::NEG_INFINITY, f32::INFINITY);
            found = found.saturating_add(1);
            if found < ups.len() {
                continue;
            }
            // Pairs of consecutive periods must agree: a sampled relay's
            // period can alternate between two sample counts (7, 9, 7, 9),
            // a pattern that repeats every two periods, which is what is
            // measured.
            let [_, u0, u1, u2, u3] = ups;
            let [s1, s2, s3] = spans;
            let (first, second) = (u2.saturating_sub(u0) as f32, u3.saturating_sub(u1) as f32);
            let (span_a, span_b) = (s1.max(s2), s2.max(s3));
            let periods_agree =
                (first - second).abs() <= PERIOD_TOLERANCE * first.max(second) + 1.0;
            let spans_agree = (span_a - span_b).abs() <= AMPLITUDE_TOLERANCE * span_a.max(span_b);
            if periods_agree && spans_agree {
                settled = Some((u1, u3));
                first_settled.get_or_insert(u3);
            }
        }
        let Some((u1, u3)) = settled else {
            // Too few switches: periods longer than a quarter of the record
            // could not have shown four, however settled.
            let [.., last_but_one, last] = ups;
            let period = last.saturating_sub(last_but_one);
            return Err(
                if (2..ups.len()).contains(&found) && period.saturating_mul(4) > len {
                    Abort::RecordTooShort
                } else {
                    Abort::NotSettled
                },
            );
        };
        // The window: the samples after u1 up to u3's.
        let window = u3.saturating_sub(u1);
        let start = u1.saturating_add(1);
        let ys = y.get(start..=u3).unwrap_or(&[]);
        let us = u.get(start..=u3).unwrap_or(&[]);
        let (high, low) = ys
            .iter()
            .fold((f32::NEG_INFINITY, f32::INFINITY), |(h, l), &v| {
                (h.max(v), l.min(v))
            });
        let omega = core::f32::consts::TAU * MEASURED_PERIODS as f32 / window as f32;
        let (y1, u1h) = harmonic(ys, us, omega);
        let pi = core::f32::consts::PI;
        // The phase of Y₁/U₁ is that of Y₁·conj(U₁); the gain |U₁|/|Y₁|.
        let mut phase = libm::atan2(
            y1[1] * u1h[0] - y1[0] * u1h[1],
            y1[0] * u1h[0] + y1[1] * u1h[1],
        ) as f32;
        if reverse {
            // The relay sees −G.
            phase -= pi;
        }
        let gain = (libm::hypot(u1h[0], u1h[1]) / libm::hypot(y1[0], y1[1])) as f32;
        let dead_time_samples = dead_time(ys, us, reverse);
        Ok(Self {
            omega,
            phase: wrap_below(phase, 0.0, core::f32::consts::TAU),
            gain,
            lead,
            amplitude: 0.5 * (high - low),
            window_start: u32::try_from(start).unwrap_or(u32::MAX),
            window_len: u32::try_from(window).unwrap_or(u32::MAX),
            dead_time_samples,
            settled_by: first_settled
                .and_then(|k| u32::try_from(k).ok())
                .unwrap_or(u32::MAX),
        })
    }
}

/// The mean over the switches in `u` of the samples from each to the turn
/// of `y` before the next: after a switch up `y` of a direct-acting
/// process falls until the new output reaches it, then rises, so the turn
/// is its least sample (its greatest after a switch down, the other way
/// round for a reverse-acting one). NaN without a switch followed by
/// another.
fn dead_time(y: &[f32], u: &[f32], reverse: bool) -> f32 {
    let switches = u.windows(2).enumerate().filter_map(|(k, w)| match w {
        [before, after] if after != before => Some((k.saturating_add(1), after > before)),
        _ => None,
    });
    let (mut sum, mut count) = (0.0f32, 0.0f32);
    let mut previous: Option<(usize, bool)> = None;
    for (k, up) in switches {
        if let Some((from, rose)) = previous
            && let Some(span) = y.get(from..k)
        {
            // The direction y ends up moving in: up after a switch up of a
            // direct-acting process.
            let sign = if rose != reverse { 1.0 } else { -1.0 };
            let turn = span
                .iter()
                .enumerate()
                .fold((0usize, f32::INFINITY), |(at, least), (i, &v)| {
                    if sign * v < least {
                        (i, sign * v)
                    } else {
                        (at, least)
                    }
                })
                .0;
            sum += turn as f32;
            count += 1.0;
        }
        previous = Some((k, up));
    }
    if count > 0.0 { sum / count } else { f32::NAN }
}

/// The fundamental of `y` and `u` at `omega`: `(Y₁, U₁)` as complex sums
/// (in `f64`; a whole number of periods, so the means fall out).
fn harmonic(y: &[f32], u: &[f32], omega: f32) -> ([f64; 2], [f64; 2]) {
    let (mut y_sum, mut u_sum) = ([0.0f64; 2], [0.0f64; 2]);
    for (k, (&y, &u)) in y.iter().zip(u).enumerate() {
        let (sin, cos) = libm::sincos(f64::from(omega) * k as f64);
        y_sum[0] += f64::from(y) * cos;
        y_sum[1] -= f64::from(y) * sin;
        u_sum[0] += f64::from(u) * cos;
        u_sum[1] -= f64::from(u) * sin;
    }
    (y_sum, u_sum)
}
