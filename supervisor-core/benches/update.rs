//! One controller update, ours against the `pid` crate, in the same run.
//!
//! Each iteration feeds the same 200-sample measurement trace (the paper's
//! baseline step response shape) to a controller, so the figure is the cost
//! of 200 updates; criterion reports it per element.

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use pid_core::{Gains, OutputLimits, Pid, PidConfig};
use std::hint::black_box;
use supervisor_core::{SupervisedPid, SupervisorConfig};

const SETPOINT: f32 = 7.5;
const SAMPLES: usize = 200;

fn trace() -> [f32; SAMPLES] {
    let mut y = [0.0f32; SAMPLES];
    for (n, value) in y.iter_mut().enumerate() {
        let t = n as f32;
        *value = SETPOINT * (1.0 - (-t / 25.0).exp() * (t / 7.0).cos());
    }
    y
}

fn config() -> PidConfig {
    PidConfig::new(OutputLimits::new(-100.0, 100.0).expect("valid limits"), 1.0)
        .expect("valid config")
}

fn baseline() -> Gains {
    Gains::new(4.56, 8.85, 5.90).expect("valid gains")
}

fn benches(c: &mut Criterion) {
    let y = trace();
    let mut group = c.benchmark_group("update");
    group.throughput(Throughput::Elements(SAMPLES as u64));

    let pid_config = config();
    group.bench_function("pid_core_bare", |b| {
        b.iter_batched_ref(
            || Pid::new(&pid_config, baseline()).expect("valid"),
            |pid| {
                for &m in &y {
                    black_box(pid.update(SETPOINT, black_box(m)).unwrap_or(0.0));
                }
            },
            BatchSize::SmallInput,
        );
    });

    group.bench_function("supervised_pid", |b| {
        let supervisor = SupervisorConfig::new(baseline(), 15.0, 1.0, 200).expect("valid");
        b.iter_batched_ref(
            || SupervisedPid::new(&pid_config, &supervisor).expect("valid"),
            |pid| {
                for &m in &y {
                    black_box(pid.update(SETPOINT, black_box(m)).unwrap_or(0.0));
                }
            },
            BatchSize::SmallInput,
        );
    });

    group.bench_function("pid_crate_4", |b| {
        // Same law in the crate's parallel form: Ki = Kp/τI·Δt, Kd = Kp·τD/Δt.
        let (kp, ti, td) = (4.56f32, 8.85f32, 5.90f32);
        b.iter_batched_ref(
            || {
                let mut pid = pid::Pid::new(SETPOINT, 100.0f32);
                pid.p(kp, 100.0).i(kp / ti, 100.0).d(kp * td, 100.0);
                pid
            },
            |pid| {
                for &m in &y {
                    black_box(pid.next_control_output(black_box(m)).output);
                }
            },
            BatchSize::SmallInput,
        );
    });
    group.finish();
}

criterion_group!(update, benches);
criterion_main!(update);
