//! A counting global allocator for the allocation tests (`no_alloc.rs` here, and
//! `dnnctl-ffi`'s `no_alloc_flight.rs`, whose `tests/tests.rs` includes this file by path):
//! it counts only the allocations of a thread inside [`counted`], on that thread's own
//! counter (the test harness's own threads, and the other tests of the binary, allocate at
//! any time, which made a process-wide count flaky; a shared counter with per-thread
//! switches still saw another counting test's allocations).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    /// Whether this thread's allocations are counted (const-initialized: reading it never
    /// allocates).
    static COUNTED: Cell<bool> = const { Cell::new(false) };
    /// This thread's allocations while counted.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    if COUNTED.try_with(Cell::get).unwrap_or(false) {
        let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// The allocations (and reallocations) this thread made in `f`.
pub fn counted(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.get();
    COUNTED.set(true);
    f();
    COUNTED.set(false);
    ALLOCATIONS.get() - before
}

/// Whether the counter sees this thread's allocations: one `Vec` counts one.
pub fn counter_works() -> bool {
    counted(|| {
        std::hint::black_box(vec![0u8; 16]);
    }) == 1
}
