//! One control step of the three axes through the C ABI beside the same step of the Rust
//! controller it wraps, on the same model and inputs (target: the C step within 10 % of the
//! Rust one): the online paper learner (default rule) from errors, and the learner beyond
//! the paper (`"learner": "ff"`, issue 22) from states with the reference ahead,
//! `dnnctl_step_ahead` against `NetController::step_ahead`. Numbers in
//! `docs/benchmarks.md`.

use std::ffi::CString;
use std::ptr;

use criterion::{criterion_group, criterion_main, Criterion};
use dnnctl_ffi::{
    dnnctl_free, dnnctl_new_from_buffer, dnnctl_step_ahead, dnnctl_step_errors, DnnctlController,
    DnnctlStatus, DnnctlStep,
};
use dnnctl_online::controller::{Measured, Reference, ReferenceAhead};
use dnnctl_online::{NetController, Settings};

#[path = "../tests/common/mod.rs"]
mod common;

fn bench(c: &mut Criterion) {
    let model = common::model_json();
    let errors = common::errors_120s();
    let mut group = c.benchmark_group("controller_step_3_axes_online");
    let mut rust = NetController::from_slice(
        model.as_bytes(),
        std::path::Path::new("bench"),
        Settings::default(),
    )
    .expect("model");
    let mut k = 0;
    group.bench_function("rust", |b| {
        b.iter(|| {
            let (e, de) = &errors[k % errors.len()];
            k += 1;
            rust.checked_step_errors(std::hint::black_box(e), std::hint::black_box(de), None)
        })
    });
    let mut h = ptr::null_mut();
    let status =
        unsafe { dnnctl_new_from_buffer(model.as_ptr(), model.len(), ptr::null(), &mut h) };
    assert_eq!(status, DnnctlStatus::Ok);
    let mut k = 0;
    group.bench_function("c_abi", |b| {
        b.iter(|| {
            let (e, de) = &errors[k % errors.len()];
            k += 1;
            let mut out = DnnctlStep::default();
            let status = unsafe {
                dnnctl_step_errors(
                    h,
                    std::hint::black_box(e.as_ptr()),
                    std::hint::black_box(de.as_ptr()),
                    ptr::null(),
                    &mut out,
                )
            };
            (status, out)
        })
    });
    unsafe { dnnctl_free(h) };
    group.finish();
}

/// The ff learner's settings, as a ROS node or a C caller passes them.
const FF: &str = r#"{"learner": "ff"}"#;

/// One step's inputs in the world frame: the vehicle at the origin heading along x, the
/// reference at the errors (so the errors are the 120 s sequence), and the reference ahead
/// 15 steps (0.15 s, the default preview) later in the same sequence.
struct StateStep {
    measured: Measured,
    reference: Reference,
    ahead: ReferenceAhead,
}

fn state_steps() -> Vec<StateStep> {
    let errors = common::errors_120s();
    let n = errors.len();
    (0..n)
        .map(|k| {
            let (e, de) = errors[k];
            let (e_ahead, de_ahead) = errors[(k + 15) % n];
            StateStep {
                measured: Measured {
                    position_m: [0.0; 3],
                    velocity_m_s: [0.0; 3],
                    yaw_rad: 0.0,
                },
                reference: Reference {
                    position_m: e,
                    velocity_m_s: de,
                    acceleration_m_s2: None,
                },
                ahead: ReferenceAhead {
                    velocity_m_s: de_ahead,
                    acceleration_m_s2: e_ahead.map(|v| -v),
                },
            }
        })
        .collect()
}

fn ff_handle(model: &str) -> *mut DnnctlController {
    let settings = CString::new(FF).expect("settings");
    let mut h = ptr::null_mut();
    let status =
        unsafe { dnnctl_new_from_buffer(model.as_ptr(), model.len(), settings.as_ptr(), &mut h) };
    assert_eq!(status, DnnctlStatus::Ok);
    h
}

fn bench_ff(c: &mut Criterion) {
    let model = common::model_json();
    let steps = state_steps();
    let mut group = c.benchmark_group("controller_step_3_axes_ff");
    let settings = Settings::from_json(FF).expect("ff settings");
    let mut rust =
        NetController::from_slice(model.as_bytes(), std::path::Path::new("bench"), settings)
            .expect("model");
    let mut k = 0;
    group.bench_function("rust_step_ahead", |b| {
        b.iter(|| {
            let s = &steps[k % steps.len()];
            k += 1;
            rust.step_ahead(
                std::hint::black_box(&s.measured),
                std::hint::black_box(&s.reference),
                std::hint::black_box(&s.ahead),
            )
        })
    });
    let h = ff_handle(&model);
    let mut k = 0;
    group.bench_function("c_abi_step_ahead", |b| {
        b.iter(|| {
            let s = &steps[k % steps.len()];
            k += 1;
            let mut out = DnnctlStep::default();
            let status = unsafe {
                dnnctl_step_ahead(
                    h,
                    std::hint::black_box(s.measured.position_m.as_ptr()),
                    std::hint::black_box(s.measured.velocity_m_s.as_ptr()),
                    s.measured.yaw_rad,
                    std::hint::black_box(s.reference.position_m.as_ptr()),
                    std::hint::black_box(s.reference.velocity_m_s.as_ptr()),
                    std::hint::black_box(s.ahead.velocity_m_s.as_ptr()),
                    std::hint::black_box(s.ahead.acceleration_m_s2.as_ptr()),
                    &mut out,
                )
            };
            (status, out)
        })
    });
    unsafe { dnnctl_free(h) };
    group.finish();
}

criterion_group!(benches, bench, bench_ff);
criterion_main!(benches);
