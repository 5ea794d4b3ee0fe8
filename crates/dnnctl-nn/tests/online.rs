//! The online learner: no allocation in the control step (a counting global allocator in
//! this test binary), the guards, the leak, and that learning moves the command the way
//! the fuzzy rule says.

use std::alloc::{GlobalAlloc, Layout as AllocLayout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};

use dnnctl_nn::model::{AxisModel, ControlMeta, ModelFile};
use dnnctl_nn::train::{train_axis, AxisData, TrainConfig};
use dnnctl_nn::{FrozenController, OnlineConfig, OnlineController, UpdateRule};

/// Counts allocations made by threads that switched counting on (the test harness runs
/// other tests on other threads at the same time).
struct Counting;
static ALLOCS: AtomicU64 = AtomicU64::new(0);
thread_local! {
    static COUNT_HERE: Cell<bool> = const { Cell::new(false) };
}

fn count(l: AllocLayout) {
    let _ = l;
    if COUNT_HERE.with(|c| c.get()) {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: AllocLayout) -> *mut u8 {
        count(l);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: AllocLayout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: AllocLayout, n: usize) -> *mut u8 {
        count(l);
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// A small DNN0 for three axes trained on a PD law (roll with the negative sign).
fn model() -> ModelFile {
    let inputs: Vec<[f64; 6]> = (0..2000)
        .map(|i| {
            let t = i as f64 * 0.01;
            let e = |t: f64| 0.3 * (0.7 * t).sin() + 0.1 * (2.3 * t).cos();
            let de = |t: f64| 0.21 * (0.7 * t).cos() - 0.23 * (2.3 * t).sin();
            [
                e(t),
                e(t - 0.01),
                e(t - 0.02),
                de(t),
                de(t - 0.01),
                de(t - 0.02),
            ]
        })
        .collect();
    let segments: Vec<u32> = (0..2000).map(|i| i / 500).collect();
    let cfg = TrainConfig {
        max_iterations: 60,
        ..TrainConfig::default()
    };
    let mut axes = Vec::new();
    for (i, (name, sign)) in [("x", 1.0), ("y", -1.0), ("z", 1.0)]
        .into_iter()
        .enumerate()
    {
        let targets: Vec<f64> = inputs
            .iter()
            .map(|x| sign * (0.8 * x[0] + 0.3 * x[3]))
            .collect();
        let d = AxisData {
            name,
            inputs: &inputs,
            targets: &targets,
            segments: &segments,
        };
        let t = train_axis(&d, &cfg, i, None).unwrap();
        let meta = ControlMeta::from_data(&inputs, &targets, Some(0.4));
        assert_eq!(meta.sign, sign);
        axes.push(AxisModel::new(name, &t.net, meta, t.record));
    }
    ModelFile::new(None, 0, axes)
}

fn inputs(k: usize) -> [[f64; 6]; 3] {
    let t = k as f64 * 0.01;
    let e = 0.2 * (0.5 * t).sin() + 0.05;
    let de = 0.1 * (0.5 * t).cos();
    [[e, e, e, de, de, de]; 3]
}

#[test]
fn control_steps_allocate_nothing() {
    let m = model();
    for rule in [
        UpdateRule::Gradient { steps: 10 },
        UpdateRule::QuasiNewton {
            memory: 10,
            eta: 1e-3,
            lambda: 1e-3,
        },
    ] {
        let cfg = OnlineConfig {
            rule,
            ..OnlineConfig::default()
        };
        let mut online = OnlineController::new(&m, &cfg).unwrap();
        let mut frozen = FrozenController::new(&m).unwrap();
        online.step(inputs(0));
        frozen.step(inputs(0));
        COUNT_HERE.with(|c| c.set(true));
        let before = ALLOCS.load(Ordering::SeqCst);
        let mut acc = 0.0;
        for k in 1..2000 {
            let u = online.step(inputs(k));
            let f = frozen.step(inputs(k));
            acc += u[0] + f[1];
        }
        let mut bad = inputs(3);
        bad[1][2] = f64::NAN;
        online.step(bad);
        let after = ALLOCS.load(Ordering::SeqCst);
        COUNT_HERE.with(|c| c.set(false));
        assert!(acc.is_finite());
        assert_eq!(
            after - before,
            0,
            "{rule:?}: allocations in the control step"
        );
    }
}

#[test]
fn learning_follows_the_fuzzy_rule_and_the_leak_pulls_back() {
    let m = model();
    // A steady positive error with no rate: phi = s1 / 2 > 0, so the command must rise on
    // x and z and fall on y (negative control sign), relative to DNN0.
    let x = [0.3, 0.3, 0.3, 0.0, 0.0, 0.0];
    let cfg = OnlineConfig {
        learning_rate: 1e-3,
        leak: 0.0,
        ..OnlineConfig::default()
    };
    let mut online = OnlineController::new(&m, &cfg).unwrap();
    let mut frozen = FrozenController::new(&m).unwrap();
    let u0 = frozen.step([x; 3]);
    let mut u = [0.0; 3];
    for _ in 0..200 {
        u = online.step([x; 3]);
    }
    assert!(u[0] > u0[0] + 1e-4, "{u:?} vs {u0:?}");
    assert!(u[1] < u0[1] - 1e-4, "{u:?} vs {u0:?}");
    assert!(u[2] > u0[2] + 1e-4, "{u:?} vs {u0:?}");

    // With a strong leak and no error, the weights return to DNN0's.
    let cfg = OnlineConfig {
        learning_rate: 1e-3,
        leak: 0.05,
        ..OnlineConfig::default()
    };
    let mut online = OnlineController::new(&m, &cfg).unwrap();
    for _ in 0..200 {
        online.step([x; 3]);
    }
    let zero = [[0.0; 6]; 3];
    for _ in 0..1000 {
        online.step(zero);
    }
    let w = online.axis(0).unwrap().params();
    let w0 = m.axes[0].to_net(std::path::Path::new("")).unwrap();
    let drift: f64 = w
        .iter()
        .zip(w0.params())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(drift < 1e-12, "drift {drift}");
}

#[test]
fn guards_count_their_events() {
    let m = model();
    let cfg = OnlineConfig {
        learning_rate: 1.0,
        weight_bound: 0.01,
        leak: 0.0,
        ..OnlineConfig::default()
    };
    let mut online = OnlineController::new(&m, &cfg).unwrap();
    let first = online.step(inputs(1));
    let mut bad = inputs(2);
    bad[0][0] = f64::NAN;
    let held = online.step(bad);
    assert_eq!(held[0], first[0], "non-finite input holds the last command");
    // Far outside the training range: the command saturates at the limit.
    let huge = [[50.0, 50.0, 50.0, 9.0, 9.0, 9.0]; 3];
    let mut u = [0.0; 3];
    for _ in 0..50 {
        u = online.step(huge);
        for a in u {
            assert!(a.abs() <= 0.4 + 1e-15);
        }
    }
    for k in 0..50 {
        online.step(inputs(k));
    }
    let ev = online.events();
    assert_eq!(ev[0].non_finite_inputs, 1);
    assert!(ev[0].saturated > 0 || ev[1].saturated > 0, "{ev:?}");
    assert!(ev[0].bounded > 0, "{ev:?}");
    // Every weight within its bound of DNN0.
    let w0 = m.axes[0].to_net(std::path::Path::new("")).unwrap();
    for (a, b) in online.axis(0).unwrap().params().iter().zip(w0.params()) {
        assert!((a - b).abs() <= 0.01 + 1e-12);
    }
    assert!(u.iter().all(|v| v.is_finite()));
    // Bad options are errors, not panics.
    let bad = OnlineConfig {
        rule: UpdateRule::Gradient { steps: 0 },
        ..OnlineConfig::default()
    };
    assert!(OnlineController::new(&m, &bad).is_err());
    let no_axes = ModelFile::new(None, 0, vec![m.axes[0].clone()]);
    assert!(FrozenController::new(&no_axes).is_err());
}
