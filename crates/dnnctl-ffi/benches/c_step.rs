//! One control step of the three axes (online, default rule) through the C ABI beside the
//! same step of the Rust controller it wraps, on the same model and errors (target: the C
//! step within 10 % of the Rust one). Numbers in `docs/benchmarks.md`.

use std::ptr;

use criterion::{criterion_group, criterion_main, Criterion};
use dnnctl_ffi::{
    dnnctl_free, dnnctl_new_from_buffer, dnnctl_step_errors, DnnctlStatus, DnnctlStep,
};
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

criterion_group!(benches, bench);
criterion_main!(benches);
