//! The cost of DDPG's training loop, against the same work's matrix
//! products on nalgebra (docs/BENCHMARKS.md, "DDPG training loop"):
//! - 2000 updates (`Agent::learn`: push a transition, one gradient step of
//!   critic and actor, Polyak averaging) of the `model-free` preset's agent
//!   from an empty buffer, as one 2000-episode Case 2 run makes them;
//! - the peer: the same 2000 updates' matrix products alone (forward, weight
//!   and input gradients of both networks) through nalgebra's `gemm` into
//!   preallocated matrices, what an implementation on nalgebra/matrixmultiply
//!   pays before its first layer norm.
//!
//! `cargo bench -p tuners --bench ddpg`

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use nalgebra::DMatrix;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use sim::Case;
use tuners::ddpg::{Agent, Hyperparameters, Transition};

const UPDATES: usize = 2000;

fn transitions(action_dim: usize) -> Vec<Transition> {
    let mut rng = Pcg64Mcg::seed_from_u64(1);
    let mut vector = |n: usize| {
        (0..n)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect::<Vec<_>>()
    };
    (0..UPDATES)
        .map(|_| Transition {
            state: vector(sim::STATE_LEN),
            action: vector(action_dim),
            reward: vector(1)[0],
            next_state: vector(sim::STATE_LEN),
        })
        .collect()
}

/// `(rows, inner, columns)` of every product in one update: per dense
/// layer, the forward product and the input gradient, plus the weight
/// gradient where the pass computes one (critic twice, actor once each way).
fn products(hyper: &Hyperparameters, action_dim: usize) -> Vec<(usize, usize, usize)> {
    let batch = hyper.batch;
    let widths = |inputs: usize, outputs: usize| {
        let mut w = vec![inputs];
        w.extend(&hyper.hidden);
        w.push(outputs);
        w
    };
    let layers = |w: &[usize], weight_gradient: bool| {
        w.windows(2)
            .flat_map(|p| {
                let (n_in, n_out) = (p[0], p[1]);
                let forward = (n_out, n_in, batch);
                let input = (n_in, n_out, batch);
                let weight = (n_out, batch, n_in);
                let mut v = vec![forward, input];
                if weight_gradient {
                    v.push(weight);
                }
                v
            })
            .collect::<Vec<_>>()
    };
    let critic = widths(sim::STATE_LEN + action_dim, 1);
    let actor = widths(sim::STATE_LEN, action_dim);
    [
        layers(&critic, true),
        layers(&actor, true),
        layers(&critic, false),
    ]
    .concat()
}

fn training_loop(c: &mut Criterion) {
    let agent = Hyperparameters::model_free();
    let dims = Case::Two.dims();
    let data = transitions(dims);
    let mut group = c.benchmark_group("ddpg, 2000 updates (model-free, Case 2)");
    group.sample_size(10);
    group.bench_function("Agent::learn", |b| {
        b.iter_batched(
            || {
                (
                    Agent::new(sim::STATE_LEN, dims, agent.clone(), 1),
                    data.clone(),
                )
            },
            |(mut agent, data)| {
                for t in data {
                    agent.learn(t);
                }
                agent
            },
            BatchSize::PerIteration,
        );
    });
    let mut matrices: Vec<_> = products(&agent, dims)
        .into_iter()
        .map(|(m, k, n)| {
            (
                DMatrix::from_element(m, k, 0.5),
                DMatrix::from_element(k, n, 0.25),
                DMatrix::<f32>::zeros(m, n),
            )
        })
        .collect();
    group.bench_function("matrix products alone", |b| {
        b.iter(|| {
            for _ in 0..UPDATES {
                for (a, x, y) in &mut matrices {
                    y.gemm(1.0, a, x, 0.0);
                }
            }
        });
    });
    group.finish();
}

criterion_group!(benches, training_loop);
criterion_main!(benches);
