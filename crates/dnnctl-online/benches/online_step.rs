//! One whole control step of the three axes (paper: 5.4 ms; the numpy peer
//! `bench/peers/online_step_numpy.py`: see `docs/benchmarks.md`). Targets: gradient-step learner
//! under 2 us, quasi-Newton under 50 us.

use criterion::{criterion_group, criterion_main, Criterion};
use dnnctl_online::learner::{LearnerConfig, UpdateRule};
use dnnctl_online::Controllers;

#[path = "../tests/common/mod.rs"]
mod common;

fn bench(c: &mut Criterion) {
    let setups = [common::setup(1.0), common::setup(-1.0), common::setup(1.0)];
    let nets = || {
        [
            common::pid_like_net(1),
            common::pid_like_net(2),
            common::pid_like_net(3),
        ]
    };
    let inputs = [
        [0.1, 0.09, 0.08, 0.2, 0.21, 0.22],
        [-0.3, -0.2, -0.1, 0.0, 0.1, 0.2],
        [0.05, 0.05, 0.05, 0.0, 0.0, 0.0],
    ];
    let mut group = c.benchmark_group("online_step_3_axes");
    let cases = [
        ("dnn0_frozen", None),
        ("gradient_1", Some(UpdateRule::Gradient { steps: 1 })),
        ("gradient_10", Some(UpdateRule::Gradient { steps: 10 })),
        (
            "quasi_newton_window_10",
            Some(UpdateRule::QuasiNewton { window: 10 }),
        ),
    ];
    for (name, rule) in cases {
        let mut ctl = match rule {
            None => Controllers::frozen(nets(), &setups),
            Some(rule) => Controllers::online(
                nets(),
                &setups,
                LearnerConfig {
                    rule,
                    ..LearnerConfig::default()
                },
            ),
        };
        group.bench_function(name, |b| b.iter(|| ctl.step(std::hint::black_box(&inputs))));
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
