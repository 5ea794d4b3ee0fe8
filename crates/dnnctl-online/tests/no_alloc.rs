//! The control step allocates nothing: a counting global allocator in this test binary,
//! counting only on the thread that asks (the test harness's own threads allocate at any
//! time, which made a process-wide count flaky).

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use common::{pid_like_net, setup};
use dnnctl_online::learner::{LearnerConfig, UpdateRule};
use dnnctl_online::Controllers;

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Whether this thread's allocations are counted (const-initialized: reading it never
    /// allocates).
    static COUNTED: Cell<bool> = const { Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTED.try_with(Cell::get).unwrap_or(false) {
            ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn a_control_step_of_three_axes_allocates_nothing() {
    let setups = [setup(1.0), setup(-1.0), setup(1.0)];
    for (rule, feedforward) in [
        (UpdateRule::Gradient { steps: 10 }, None),
        (UpdateRule::QuasiNewton { window: 10 }, None),
        (
            UpdateRule::Gradient { steps: 1 },
            Some(dnnctl_online::FeedForwardConfig::default()),
        ),
    ] {
        let nets = [pid_like_net(1), pid_like_net(2), pid_like_net(3)];
        let mut online = Controllers::online(
            nets,
            &setups,
            LearnerConfig {
                rule,
                feedforward,
                ..LearnerConfig::default()
            },
        );
        let mut frozen =
            Controllers::frozen([pid_like_net(1), pid_like_net(2), pid_like_net(3)], &setups);
        let inputs = [
            [0.1, 0.1, 0.1, 0.2, 0.2, 0.2],
            [-0.3, -0.2, -0.1, 0.0, 0.1, 0.2],
            [f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0],
        ];
        online.step(&inputs);
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        COUNTED.set(true);
        let with_reference = inputs.map(|errors| dnnctl_online::learner::StepInput {
            errors,
            reference_acceleration_m_s2: 3.0,
            reference_velocity_m_s: 1.0,
        });
        for _ in 0..1000 {
            std::hint::black_box(online.step(std::hint::black_box(&inputs)));
            std::hint::black_box(online.step_with(std::hint::black_box(&with_reference)));
            std::hint::black_box(frozen.step(std::hint::black_box(&inputs)));
        }
        COUNTED.set(false);
        assert_eq!(ALLOCATIONS.load(Ordering::SeqCst) - before, 0, "{rule:?}");
        // the counter sees this thread's allocations
        COUNTED.set(true);
        std::hint::black_box(vec![0u8; 16]);
        COUNTED.set(false);
        assert_eq!(ALLOCATIONS.load(Ordering::SeqCst) - before, 1);
    }
}
