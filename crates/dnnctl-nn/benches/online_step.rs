//! One whole control step of the online learner for three axes (fuzzy correction, forward,
//! update, leak, guards), per update rule, and the frozen DNN0 step. The net is the paper's
//! 6-6-6-1 with random weights and unit scaling (the step's cost does not depend on them).

use criterion::{criterion_group, criterion_main, Criterion};
use dnnctl_nn::model::{AxisModel, ControlMeta, ModelFile};
use dnnctl_nn::train::{Optimizer, Termination, TrainingRecord};
use dnnctl_nn::{
    FrozenController, Layout, Net, OnlineConfig, OnlineController, Scaling, UpdateRule,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn model() -> ModelFile {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let layout = Layout::new(&[6, 6]).unwrap();
    let record = TrainingRecord {
        seed: 0,
        optimizer: Optimizer::Bfgs,
        l2: 0.0,
        random_search_iterations: 0,
        initial_nse: 1.0,
        iterations: 0,
        best_iteration: 0,
        termination: Termination::MaxIterations,
        restarts: 0,
        evaluations: 0,
        train_rows: 0,
        validation_rows: 0,
        validation_segments: vec![],
        train_nse: 1.0,
        validation_nse: None,
    };
    let axes = ["x", "y", "z"]
        .iter()
        .map(|a| {
            let p = (0..layout.n_params())
                .map(|_| rng.random_range(-1.0..1.0))
                .collect();
            let net = Net::new(
                layout.clone(),
                p,
                Scaling::MinimumMaximum {
                    minimum: vec![-1.0; 6],
                    maximum: vec![1.0; 6],
                },
                Scaling::MinimumMaximum {
                    minimum: vec![-1.0],
                    maximum: vec![1.0],
                },
            )
            .unwrap();
            let meta = ControlMeta {
                sign: 1.0,
                command_limit: 1.0,
                e_range: [-1.0, 1.0],
                edot_range: [-1.0, 1.0],
                u_range: [-1.0, 1.0],
                fuzzy_e_scale: 1.0,
                fuzzy_edot_scale: 1.0,
            };
            AxisModel::new(a, &net, meta, record.clone())
        })
        .collect();
    ModelFile::new(None, 0, axes)
}

fn bench(c: &mut Criterion) {
    let m = model();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let xs: Vec<[[f64; 6]; 3]> = (0..1024)
        .map(|_| {
            let mut v = [[0.0f64; 6]; 3];
            v.iter_mut()
                .flatten()
                .for_each(|x| *x = rng.random_range(-1.0..1.0));
            v
        })
        .collect();
    let mut g = c.benchmark_group("control_step_3_axes");
    for (name, rule) in [
        ("gradient_1", UpdateRule::Gradient { steps: 1 }),
        ("gradient_10", UpdateRule::Gradient { steps: 10 }),
        (
            "quasi_newton_m10",
            UpdateRule::QuasiNewton {
                memory: 10,
                eta: 1e-3,
                lambda: 1e-3,
            },
        ),
    ] {
        let cfg = OnlineConfig {
            rule,
            ..OnlineConfig::default()
        };
        let mut online = OnlineController::new(&m, &cfg).unwrap();
        let mut k = 0;
        g.bench_function(name, |b| {
            b.iter(|| {
                k = (k + 1) % xs.len();
                online.step(xs[k])
            })
        });
    }
    let mut frozen = FrozenController::new(&m).unwrap();
    let mut k = 0;
    g.bench_function("frozen_dnn0", |b| {
        b.iter(|| {
            k = (k + 1) % xs.len();
            frozen.step(xs[k])
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
