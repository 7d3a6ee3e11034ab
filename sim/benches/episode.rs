//! One 200-sample episode of the paper's loop, and the full Case 2 map.

use criterion::{Criterion, criterion_group, criterion_main};
use sim::stability::StabilityMap;
use sim::{Case, LoopSetup, Simulator, paper_baseline};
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
    group.finish();
}

fn map(c: &mut Criterion) {
    let sim = Simulator::new(LoopSetup::paper(Case::Two)).expect("paper setup");
    let mut group = c.benchmark_group("stability_map");
    group.sample_size(10);
    group.bench_function("case2_step_0.2_195075_points", |b| {
        b.iter(|| black_box(StabilityMap::compute(&sim, Case::Two, 0.2)));
    });
    group.finish();
}

criterion_group!(benches, episode, map);
criterion_main!(benches);
