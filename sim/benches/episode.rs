//! One 200-sample episode of the paper's loop; eight of them one at a time
//! against one SIMD batch of eight (the map's unit of work); the full Case 2
//! map.

use criterion::{Criterion, criterion_group, criterion_main};
use sim::stability::{GridSpec, StabilityMap};
use sim::{Case, F32x8, LoopSetup, Simulator, paper_baseline};
use std::hint::black_box;

fn episode(c: &mut Criterion) {
    let mut sim = Simulator::new(LoopSetup::paper(Case::Two)).expect("paper setup");
    let mut group = c.benchmark_group("episode");
    group.bench_function("outcome_200_samples", |b| {
        b.iter(|| black_box(sim.outcome(black_box(paper_baseline()))));
    });
    group.bench_function("recorded_200_samples", |b| {
        b.iter(|| black_box(sim.episode(black_box(paper_baseline()))));
    });
    // Eight neighbouring Case 2 grid points, as the map batches them.
    let eight: Vec<_> = GridSpec::paper()
        .points(Case::Two)
        .into_iter()
        .skip(80_000)
        .take(8)
        .collect();
    group.bench_function("eight_one_at_a_time", |b| {
        b.iter(|| {
            for &gains in &eight {
                black_box(sim.unsupervised_outcome(black_box(gains)));
            }
        });
    });
    group.bench_function("eight_in_simd_lanes", |b| {
        b.iter(|| black_box(sim.unsupervised_lanes::<F32x8>(black_box(&eight))));
    });
    group.finish();
}

fn map(c: &mut Criterion) {
    let sim = Simulator::new(LoopSetup::paper(Case::Two)).expect("paper setup");
    let mut group = c.benchmark_group("stability_map");
    group.sample_size(10);
    group.bench_function("case2_step_0.2_195075_points", |b| {
        b.iter(|| {
            black_box(StabilityMap::compute(
                &sim,
                Case::Two,
                &GridSpec::paper(),
                &Default::default(),
            ))
        });
    });
    group.finish();
}

criterion_group!(benches, episode, map);
criterion_main!(benches);
