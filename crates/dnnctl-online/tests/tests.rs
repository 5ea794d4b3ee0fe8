//! dnnctl-online's integration tests, one test binary (each file of `tests/` a module, as
//! the root crate's `tests/tests.rs`): a binary per file was linked once per file, the
//! workspace's slowest part of a warm build (docs/benchmarks.md). A new `tests/x.rs` needs
//! a `mod x;` here (the root's `tests/layout.rs` fails until it has one). The shared
//! helpers are declared once, below; the files `use crate::common` and the like.

/// The PID-like DNN0 of the tests (`common/`).
mod common;
/// The counting global allocator, this binary's allocator (it counts only the thread
/// inside `counted`, so the other tests do not disturb `no_alloc`).
mod counting;

mod learner;
mod no_alloc;
mod persistent;
