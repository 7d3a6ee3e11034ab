//! The networks' inner loops over a minibatch, on matrices stored one
//! feature per row with the batch's samples contiguous (`x[i·n + j]`: feature
//! `i` of sample `j`).
//!
//! Hand-written rather than nalgebra/matrixmultiply: at these sizes (about
//! 40 × 33 by 32 samples) the general kernels spend their time packing
//! operands and on edge tiles (docs/BENCHMARKS.md, "DDPG training loop").
//! Each loop here runs over samples, a vector of them at a time (each
//! sample one lane, its arithmetic that of a sample alone), and
//! [`pulp::Arch`] runs it compiled for the best instruction set the CPU has
//! (AVX-512, AVX2 + FMA or the baseline), chosen at run time without
//! `unsafe` in this crate.
//!
//! Every product accumulates with `mul_add` (one rounding) in a fixed order,
//! and a sum over samples keeps sixteen partial sums (`LANES`, whatever the
//! vector width) combined in a fixed order: the result is the same bits
//! whichever instruction set runs it.

use pulp::{Arch, Simd, WithSimd};

/// Partial sums of a sum over samples: sixteen, one AVX-512 register or two
/// AVX2 ones.
const LANES: usize = 16;

/// Runs `op` compiled for the best instruction set of this CPU.
fn dispatch<Op: WithSimd>(op: Op) -> Op::Output {
    Arch::new().dispatch(op)
}

/// A matrix given by a flat slice and its steps: `a(r, c) =
/// values[r·row_step + c·column_step]`.
#[derive(Clone, Copy, Debug)]
pub struct Strided<'a> {
    /// The elements.
    pub values: &'a [f32],
    /// Distance between rows.
    pub row_step: usize,
    /// Distance between columns.
    pub column_step: usize,
}

impl Strided<'_> {
    #[inline(always)]
    fn at(&self, row: usize, column: usize) -> f32 {
        self.values[row * self.row_step + column * self.column_step]
    }
}

/// What a product starts each output from.
#[derive(Clone, Copy, Debug)]
pub enum Start<'a> {
    /// 0.
    Zero,
    /// The row's bias.
    Bias(&'a [f32]),
    /// The output's own value: the product is added into it.
    Accumulate,
}

/// `y[r][j] = start + Σ_c a(r, c)·x[c][j]` for `r < rows`, `c < inner`,
/// `j < n` (`x` is `inner × n`, `y` is `rows × n`).
pub fn product(
    a: Strided<'_>,
    (rows, inner): (usize, usize),
    x: &[f32],
    start: Start<'_>,
    y: &mut [f32],
    n: usize,
) {
    dispatch(Product {
        a,
        rows,
        inner,
        x,
        start,
        y,
        n,
    });
}

struct Product<'a> {
    a: Strided<'a>,
    rows: usize,
    inner: usize,
    x: &'a [f32],
    start: Start<'a>,
    y: &'a mut [f32],
    n: usize,
}

/// Vectors of samples in the widest group: with four rows, sixteen
/// accumulator registers (of AVX-512's 32; AVX2's 16 spill some).
const GROUP: usize = 4;

impl WithSimd for Product<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        let Self {
            a,
            rows,
            inner,
            x,
            start,
            y,
            n,
        } = self;
        if n == 0 {
            return;
        }
        let initial = |r: usize| match start {
            Start::Bias(b) => Some(b[r]),
            Start::Zero => Some(0.0),
            Start::Accumulate => None,
        };
        let x = &x[..inner * n];
        // Four rows at a time: sixteen independent accumulator registers
        // cover the FMA units' latency and share each load of `x`.
        let mut quads = y[..rows * n].chunks_exact_mut(4 * n);
        let mut r = 0;
        for quad in &mut quads {
            let (first, rest) = quad.split_at_mut(n);
            let (second, rest) = rest.split_at_mut(n);
            let (third, fourth) = rest.split_at_mut(n);
            let rows = [
                (r, initial(r), first),
                (r + 1, initial(r + 1), second),
                (r + 2, initial(r + 2), third),
                (r + 3, initial(r + 3), fourth),
            ];
            sweep(simd, &a, rows, x, n);
            r += 4;
        }
        for single in quads.into_remainder().chunks_exact_mut(n) {
            sweep(simd, &a, [(r, initial(r), single)], x, n);
            r += 1;
        }
    }
}

/// One output row of a product: its index in `a`, what it starts from
/// (`None`: its own value) and its `n` values.
type OutputRow<'y> = (usize, Option<f32>, &'y mut [f32]);

/// `ROWS` rows of a product over all `n` samples: groups of [`GROUP`]
/// vectors, then single vectors, then one sample at a time. Every output
/// is the same chain of `mul_add` whichever way it is reached.
#[inline(always)]
fn sweep<S: Simd, const ROWS: usize>(
    simd: S,
    a: &Strided<'_>,
    mut rows: [OutputRow<'_>; ROWS],
    x: &[f32],
    n: usize,
) {
    let mut from = 0;
    while from + GROUP * S::F32_LANES <= n {
        group::<S, GROUP, ROWS>(simd, a, &mut rows, x, n, from);
        from += GROUP * S::F32_LANES;
    }
    while from + S::F32_LANES <= n {
        group::<S, 1, ROWS>(simd, a, &mut rows, x, n, from);
        from += S::F32_LANES;
    }
    // The rows side by side here too: independent chains, which one
    // sample alone (the actor's action) runs as fast as the CPU overlaps
    // them.
    for j in from..n {
        let mut totals = [0.0; ROWS];
        for (c, &v) in x.iter().skip(j).step_by(n).enumerate() {
            for (t, (r, _, _)) in totals.iter_mut().zip(rows.iter()) {
                *t = a.at(*r, c).mul_add(v, *t);
            }
        }
        for (t, (_, start, out)) in totals.iter().zip(rows.iter_mut()) {
            out[j] = t + start.unwrap_or(out[j]);
        }
    }
}

/// `BLOCKS` vectors of samples from `from`, for each of `ROWS` rows.
#[inline(always)]
fn group<S: Simd, const BLOCKS: usize, const ROWS: usize>(
    simd: S,
    a: &Strided<'_>,
    rows: &mut [OutputRow<'_>; ROWS],
    x: &[f32],
    n: usize,
    from: usize,
) {
    let width = BLOCKS * S::F32_LANES;
    let mut acc = [[simd.splat_f32s(0.0); BLOCKS]; ROWS];
    for (c, x_row) in x.chunks_exact(n).enumerate() {
        let (vectors, _) = S::as_simd_f32s(&x_row[from..from + width]);
        for (row_acc, (r, _, _)) in acc.iter_mut().zip(rows.iter()) {
            let coefficient = simd.splat_f32s(a.at(*r, c));
            for (s, &v) in row_acc.iter_mut().zip(vectors) {
                *s = simd.mul_add_f32s(coefficient, v, *s);
            }
        }
    }
    for (row_acc, (_, start, out)) in acc.iter().zip(rows.iter_mut()) {
        let (outputs, _) = S::as_mut_simd_f32s(&mut out[from..from + width]);
        for (o, &s) in outputs.iter_mut().zip(row_acc) {
            let base = start.map_or(*o, |b| simd.splat_f32s(b));
            *o = simd.add_f32s(s, base);
        }
    }
}

/// `Σ_j u[j]·v[j]` over `n` samples: sixteen partial sums, then combined in
/// a fixed order.
#[inline(always)]
fn dot(u: &[f32], v: &[f32]) -> f32 {
    let mut acc = [0.0; LANES];
    let (u_blocks, u_tail) = u.as_chunks::<LANES>();
    let (v_blocks, v_tail) = v.as_chunks::<LANES>();
    for (ub, vb) in u_blocks.iter().zip(v_blocks) {
        for ((s, &p), &q) in acc.iter_mut().zip(ub).zip(vb) {
            *s = p.mul_add(q, *s);
        }
    }
    let mut total = combine(acc);
    for (&p, &q) in u_tail.iter().zip(v_tail) {
        total = p.mul_add(q, total);
    }
    total
}

/// `Σ_j u[j]`, in the order of [`dot`].
#[inline(always)]
fn sum(u: &[f32]) -> f32 {
    let mut acc = [0.0; LANES];
    let (blocks, tail) = u.as_chunks::<LANES>();
    for block in blocks {
        for (s, &p) in acc.iter_mut().zip(block) {
            *s += p;
        }
    }
    tail.iter().fold(combine(acc), |total, &p| total + p)
}

/// Pairwise, in a fixed order.
#[inline(always)]
fn combine(acc: [f32; LANES]) -> f32 {
    let mut width = LANES;
    let mut acc = acc;
    while width > 1 {
        width /= 2;
        let (low, high) = acc.split_at_mut(width);
        for (a, &b) in low.iter_mut().zip(high.iter()) {
            *a += b;
        }
    }
    acc[0]
}

/// A dense layer's parameter gradients, added into `gw` (`outputs ×
/// inputs`, row-major) and `gb`: `gw[o][k] += Σ_j d[o][j]·x[k][j]`, `gb[o]
/// += Σ_j d[o][j]`. `scratch` holds `x` transposed and the product, each
/// row padded to whole lane blocks.
pub fn dense_gradients(
    d: &[f32],
    x: &[f32],
    (inputs, outputs): (usize, usize),
    (gw, gb): (&mut [f32], &mut [f32]),
    scratch: &mut GradientScratch,
    n: usize,
) {
    // gw = d · xᵀ: a product over samples with the inputs side by side,
    // padded with zeros so that no input falls in a scalar tail.
    let width = padded(inputs);
    let transposed = &mut scratch.transposed[..n * width];
    for (j, row) in transposed.chunks_exact_mut(width).enumerate() {
        let (values, padding) = row.split_at_mut(inputs);
        for (t, &v) in values.iter_mut().zip(x[j..].iter().step_by(n)) {
            *t = v;
        }
        padding.fill(0.0);
    }
    let samples = Strided {
        values: d,
        row_step: n,
        column_step: 1,
    };
    let product_rows = &mut scratch.product[..outputs * width];
    product(
        samples,
        (outputs, n),
        transposed,
        Start::Zero,
        product_rows,
        width,
    );
    for (g_row, p_row) in gw
        .chunks_exact_mut(inputs)
        .zip(product_rows.chunks_exact(width))
    {
        g_row.iter_mut().zip(p_row).for_each(|(g, p)| *g += p);
    }
    dispatch(RowSums { d, gb, n });
}

/// `count` rounded up to whole lane blocks.
const fn padded(count: usize) -> usize {
    count.div_ceil(LANES) * LANES
}

/// Room for [`dense_gradients`] of layers up to `widest` wide over `n`
/// samples.
#[derive(Clone, Debug, Default)]
pub struct GradientScratch {
    transposed: Vec<f32>,
    product: Vec<f32>,
}

impl GradientScratch {
    /// For layers of at most `widest` inputs and outputs, `n` samples.
    pub fn new(widest: usize, n: usize) -> Self {
        Self {
            transposed: vec![0.0; n * padded(widest)],
            product: vec![0.0; widest * padded(widest)],
        }
    }
}

struct RowSums<'a> {
    d: &'a [f32],
    gb: &'a mut [f32],
    n: usize,
}

impl WithSimd for RowSums<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, _: S) {
        for (g, d_row) in self.gb.iter_mut().zip(self.d.chunks_exact(self.n)) {
            *g += sum(d_row);
        }
    }
}

/// What a layer normalisation's forward pass keeps for the backward pass.
#[derive(Clone, Debug, Default)]
pub struct NormStatistics {
    /// `x̂ = (x − mean)/√(var + ε)`, `dim × n`.
    pub normalised: Vec<f32>,
    /// `1/√(var + ε)` per sample.
    pub inverse_std: Vec<f32>,
}

impl NormStatistics {
    /// Room for `dim` features of `n` samples.
    pub fn new(dim: usize, n: usize) -> Self {
        Self {
            normalised: vec![0.0; dim * n],
            inverse_std: vec![0.0; n],
        }
    }
}

/// Layer normalisation per sample: `y = γ ⊙ x̂ + β`, `x̂` and `1/√(var + ε)`
/// kept in `stats`.
pub fn norm_forward(
    x: &[f32],
    (gamma, beta): (&[f32], &[f32]),
    epsilon: f32,
    stats: &mut NormStatistics,
    y: &mut [f32],
    n: usize,
) {
    dispatch(NormForward {
        x,
        gamma,
        beta,
        epsilon,
        stats,
        y,
        n,
    });
}

struct NormForward<'a> {
    x: &'a [f32],
    gamma: &'a [f32],
    beta: &'a [f32],
    epsilon: f32,
    stats: &'a mut NormStatistics,
    y: &'a mut [f32],
    n: usize,
}

impl WithSimd for NormForward<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        let Self {
            x,
            gamma,
            beta,
            epsilon,
            stats,
            y,
            n,
        } = self;
        let dim = gamma.len();
        let scale = simd.splat_f32s(1.0 / dim as f32);
        let epsilon = simd.splat_f32s(epsilon);
        let (zero, one) = (simd.splat_f32s(0.0), simd.splat_f32s(1.0));
        let x = &x[..dim * n];
        let x_rows = || x.chunks_exact(n);
        // A vector of samples at a time, its sums over the features in
        // order, in registers.
        for from in (0..n).step_by(S::F32_LANES) {
            let mut mean = zero;
            for row in x_rows() {
                mean = simd.add_f32s(mean, load(simd, row, from));
            }
            let mean = simd.mul_f32s(mean, scale);
            let mut variance = zero;
            for row in x_rows() {
                let centred = simd.sub_f32s(load(simd, row, from), mean);
                variance = simd.add_f32s(variance, simd.mul_f32s(centred, centred));
            }
            let spread = simd.add_f32s(simd.mul_f32s(variance, scale), epsilon);
            let inv = simd.div_f32s(one, simd.sqrt_f32s(spread));
            store(simd, &mut stats.inverse_std, from, inv);
            let rows = x_rows()
                .zip(stats.normalised.chunks_exact_mut(n))
                .zip(y.chunks_exact_mut(n));
            for (((x_row, hat_row), y_row), (&g, &b)) in rows.zip(gamma.iter().zip(beta)) {
                let h = simd.mul_f32s(simd.sub_f32s(load(simd, x_row, from), mean), inv);
                store(simd, hat_row, from, h);
                let (g, b) = (simd.splat_f32s(g), simd.splat_f32s(b));
                store(simd, y_row, from, simd.mul_add_f32s(h, g, b));
            }
        }
    }
}

/// The vector of samples `from..` of `row`, partial at its end.
#[inline(always)]
fn load<S: Simd>(simd: S, row: &[f32], from: usize) -> S::f32s {
    let part = &row[from..row.len().min(from + S::F32_LANES)];
    match S::as_simd_f32s(part).0.first() {
        Some(&full) => full,
        None => simd.partial_load_f32s(part),
    }
}

/// Stores `values` into the samples `from..` of `row`, partial at its end.
#[inline(always)]
fn store<S: Simd>(simd: S, row: &mut [f32], from: usize, values: S::f32s) {
    let end = row.len().min(from + S::F32_LANES);
    let part = &mut row[from..end];
    match S::as_mut_simd_f32s(part).0.first_mut() {
        Some(full) => *full = values,
        None => simd.partial_store_f32s(part, values),
    }
}

/// Back through a layer normalisation: `dx = inv/N·(N·dx̂ − Σdx̂ − x̂·
/// Σ(dx̂ ⊙ x̂))` with `dx̂ = dy ⊙ γ`; `γ`'s and `β`'s gradients added into
/// `grads` when given.
pub fn norm_backward(
    dy: &[f32],
    gamma: &[f32],
    stats: &NormStatistics,
    grads: Option<(&mut [f32], &mut [f32])>,
    dx: &mut [f32],
    n: usize,
) {
    dispatch(NormBackward {
        dy,
        gamma,
        stats,
        grads,
        dx,
        n,
    });
}

struct NormBackward<'a> {
    dy: &'a [f32],
    gamma: &'a [f32],
    stats: &'a NormStatistics,
    grads: Option<(&'a mut [f32], &'a mut [f32])>,
    dx: &'a mut [f32],
    n: usize,
}

impl WithSimd for NormBackward<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        let Self {
            dy,
            gamma,
            stats,
            grads,
            dx,
            n,
        } = self;
        let dim = gamma.len();
        let hat = &stats.normalised;
        if let Some((g_gamma, g_beta)) = grads {
            for (((gg, gb), dy_row), hat_row) in g_gamma
                .iter_mut()
                .zip(g_beta.iter_mut())
                .zip(dy.chunks_exact(n))
                .zip(hat.chunks_exact(n))
            {
                *gg += dot(dy_row, hat_row);
                *gb += sum(dy_row);
            }
        }
        let count = simd.splat_f32s(dim as f32);
        let zero = simd.splat_f32s(0.0);
        let rows = || dy.chunks_exact(n).zip(hat.chunks_exact(n)).zip(gamma);
        for from in (0..n).step_by(S::F32_LANES) {
            let (mut total, mut projection) = (zero, zero);
            for ((dy_row, hat_row), &g) in rows() {
                let d_hat = simd.mul_f32s(load(simd, dy_row, from), simd.splat_f32s(g));
                total = simd.add_f32s(total, d_hat);
                projection = simd.mul_add_f32s(d_hat, load(simd, hat_row, from), projection);
            }
            let scaled = simd.div_f32s(load(simd, &stats.inverse_std, from), count);
            for (((dy_row, hat_row), &g), dx_row) in rows().zip(dx.chunks_exact_mut(n)) {
                let d_hat = simd.mul_f32s(load(simd, dy_row, from), simd.splat_f32s(g));
                let centred = simd.sub_f32s(simd.mul_f32s(count, d_hat), total);
                let h = load(simd, hat_row, from);
                let value =
                    simd.mul_f32s(scaled, simd.sub_f32s(centred, simd.mul_f32s(h, projection)));
                store(simd, dx_row, from, value);
            }
        }
    }
}

/// `values[i] = f(values[i], other[i])` for every `i`, vectorised.
pub fn zip_apply(values: &mut [f32], other: &[f32], f: impl Fn(f32, f32) -> f32) {
    dispatch(ZipApply { values, other, f });
}

struct ZipApply<'a, F> {
    values: &'a mut [f32],
    other: &'a [f32],
    f: F,
}

impl<F: Fn(f32, f32) -> f32> WithSimd for ZipApply<'_, F> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, _: S) {
        let f = self.f;
        for (v, &o) in self.values.iter_mut().zip(self.other) {
            *v = f(*v, o);
        }
    }
}

/// One Adam step over `params` (`m`, `v` the moments, `c1`, `c2` the bias
/// corrections).
pub fn adam_step(
    params: &mut [f32],
    grads: &[f32],
    moments: (&mut [f32], &mut [f32]),
    rates: AdamRates,
) {
    dispatch(AdamStep {
        params,
        grads,
        first: moments.0,
        second: moments.1,
        rates,
    });
}

/// The coefficients of one Adam step.
#[derive(Clone, Copy, Debug)]
pub struct AdamRates {
    /// Learning rate.
    pub learning_rate: f32,
    /// `β₁`, `β₂`.
    pub betas: (f32, f32),
    /// `1 − β₁ᵗ`, `1 − β₂ᵗ`.
    pub corrections: (f32, f32),
    /// `ε`.
    pub epsilon: f32,
}

struct AdamStep<'a> {
    params: &'a mut [f32],
    grads: &'a [f32],
    first: &'a mut [f32],
    second: &'a mut [f32],
    rates: AdamRates,
}

impl WithSimd for AdamStep<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, _: S) {
        let AdamRates {
            learning_rate,
            betas: (beta1, beta2),
            corrections: (c1, c2),
            epsilon,
        } = self.rates;
        // Multiplications where the textbook divides: a vector division or
        // square root costs as much as a dozen products.
        let (step, inverse_c2) = (learning_rate / c1, 1.0 / c2);
        for (((p, g), m), v) in self
            .params
            .iter_mut()
            .zip(self.grads)
            .zip(self.first.iter_mut())
            .zip(self.second.iter_mut())
        {
            *m = flush(beta1 * *m + (1.0 - beta1) * g);
            *v = flush(beta2 * *v + (1.0 - beta2) * g * g);
            *p -= step * *m / ((*v * inverse_c2).sqrt() + epsilon);
        }
    }
}

/// `x`, or 0 when it is subnormal. A moment whose gradient stays 0 (a
/// unit that no longer fires) decays by `β₁` per step and is subnormal in
/// f32 within a thousand steps; arithmetic on subnormals is tens of times
/// slower on x86, and the CPU's flush-to-zero mode needs `unsafe`.
#[inline(always)]
fn flush(x: f32) -> f32 {
    if x.abs() < f32::MIN_POSITIVE { 0.0 } else { x }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn product_matches_the_definition_on_and_off_the_lanes() {
        // Groups (four vectors), single vectors and a scalar tail, for
        // vectors of 8 and 16.
        for n in [1, 7, 8, 13, 16, 32, 45, 64, 70, 85] {
            let (rows, inner) = (5, 3);
            let a: Vec<f32> = (0..rows * inner).map(|v| v as f32 * 0.1 - 0.7).collect();
            let x: Vec<f32> = (0..inner * n).map(|v| (v * 7 % 11) as f32 - 5.0).collect();
            let bias = [0.5, -1.0, 2.0, 0.0, 3.0];
            let a_view = Strided {
                values: &a,
                row_step: 1,
                column_step: rows,
            };
            let prior: Vec<f32> = (0..rows * n).map(|v| v as f32 * 0.5).collect();
            let (mut biased, mut zero, mut added) =
                (vec![9.0; rows * n], vec![9.0; rows * n], prior.clone());
            product(
                a_view,
                (rows, inner),
                &x,
                Start::Bias(&bias),
                &mut biased,
                n,
            );
            product(a_view, (rows, inner), &x, Start::Zero, &mut zero, n);
            product(a_view, (rows, inner), &x, Start::Accumulate, &mut added, n);
            for r in 0..rows {
                for j in 0..n {
                    let at = r * n + j;
                    let sum: f32 = (0..inner).map(|c| a[r + c * rows] * x[c * n + j]).sum();
                    assert!((biased[at] - bias[r] - sum).abs() < 1e-5, "{n}: {r} {j}");
                    assert!((zero[at] - sum).abs() < 1e-5, "{n}: {r} {j}");
                    assert!((added[at] - prior[at] - sum).abs() < 1e-5, "{n}: {r} {j}");
                }
            }
        }
    }

    /// `(name, what the kernel wrote)` on every instruction set this CPU
    /// has: `$op` builds the kernel writing into `$y`, `$len` long.
    macro_rules! on_every_instruction_set {
        ($len:expr, |$y:ident| $op:expr) => {{
            let mut results: Vec<(&str, Vec<f32>)> = Vec::new();
            {
                let mut out = vec![0.0; $len];
                let $y = out.as_mut_slice();
                Simd::vectorize(pulp::Scalar::new(), $op);
                results.push(("scalar", out));
            }
            #[cfg(target_arch = "x86_64")]
            if let Some(simd) = pulp::x86::V3::try_new() {
                let mut out = vec![0.0; $len];
                let $y = out.as_mut_slice();
                Simd::vectorize(simd, $op);
                results.push(("AVX2", out));
            }
            #[cfg(target_arch = "x86_64")]
            if let Some(simd) = pulp::x86::V4::try_new() {
                let mut out = vec![0.0; $len];
                let $y = out.as_mut_slice();
                Simd::vectorize(simd, $op);
                results.push(("AVX-512", out));
            }
            results
        }};
    }

    #[test]
    fn every_instruction_set_computes_the_same_bits() {
        let n = 85; // a group, a single vector and a scalar tail with 16 lanes
        let (rows, inner) = (6, 9);
        let a: Vec<f32> = (0..rows * inner)
            .map(|v| ((v * 37 % 23) as f32).sin())
            .collect();
        let x: Vec<f32> = (0..inner * n)
            .map(|v| ((v * 11 % 29) as f32).cos() * 3.0)
            .collect();
        let bias: Vec<f32> = (0..rows).map(|v| v as f32 / 7.0).collect();
        let weights = Strided {
            values: &a,
            row_step: inner,
            column_step: 1,
        };
        let products = on_every_instruction_set!(rows * n, |y| Product {
            a: weights,
            rows,
            inner,
            x: &x,
            start: Start::Bias(&bias),
            y,
            n,
        });
        let gamma: Vec<f32> = (0..inner).map(|v| 1.0 + v as f32 / 10.0).collect();
        let beta: Vec<f32> = (0..inner).map(|v| v as f32 / 20.0).collect();
        let mut stats = NormStatistics::new(inner, n);
        let norms = on_every_instruction_set!(inner * n, |y| NormForward {
            x: &x,
            gamma: &gamma,
            beta: &beta,
            epsilon: 1e-5,
            stats: &mut stats,
            y,
            n,
        });
        let dy: Vec<f32> = (0..inner * n)
            .map(|v| ((v * 5 % 13) as f32).sin())
            .collect();
        let backward = on_every_instruction_set!(inner * n, |y| NormBackward {
            dy: &dy,
            gamma: &gamma,
            stats: &stats,
            grads: None,
            dx: y,
            n,
        });
        for results in [products, norms, backward] {
            let (first, reference) = &results[0];
            for (name, result) in &results[1..] {
                let same = result
                    .iter()
                    .zip(reference)
                    .all(|(p, q)| p.to_bits() == q.to_bits());
                assert!(same, "{name} differs from {first}");
            }
        }
    }

    #[test]
    fn dense_gradients_match_the_definition() {
        let (inputs, outputs, n) = (3, 2, 11);
        let d: Vec<f32> = (0..outputs * n).map(|v| (v % 5) as f32 - 2.0).collect();
        let x: Vec<f32> = (0..inputs * n).map(|v| (v % 7) as f32 * 0.5).collect();
        let (mut gw, mut gb) = (vec![1.0; outputs * inputs], vec![2.0; outputs]);
        let mut scratch = GradientScratch::new(3, n);
        dense_gradients(
            &d,
            &x,
            (inputs, outputs),
            (&mut gw, &mut gb),
            &mut scratch,
            n,
        );
        for o in 0..outputs {
            let row_sum: f32 = (0..n).map(|j| d[o * n + j]).sum();
            assert!((gb[o] - 2.0 - row_sum).abs() < 1e-5);
            for k in 0..inputs {
                let expected: f32 = (0..n).map(|j| d[o * n + j] * x[k * n + j]).sum();
                assert!((gw[o * inputs + k] - 1.0 - expected).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn dot_and_sum_match_the_definition() {
        for n in [0, 1, 8, 9, 32, 33] {
            let u: Vec<f32> = (0..n).map(|v| f32::from(v as u8) * 0.25 - 3.0).collect();
            let v: Vec<f32> = (0..n).map(|v| f32::from((v * 5 % 7) as u8)).collect();
            let expected: f32 = u.iter().zip(&v).map(|(a, b)| a * b).sum();
            assert!((dot(&u, &v) - expected).abs() < 1e-5);
            assert!((sum(&u) - u.iter().sum::<f32>()).abs() < 1e-5);
        }
    }
}
