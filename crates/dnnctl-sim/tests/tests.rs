//! dnnctl-sim's integration tests, one test binary (each file of `tests/` a module, as the
//! root crate's `tests/tests.rs`): a binary per file was linked once per file, the
//! workspace's slowest part of a warm build (docs/benchmarks.md). A new `tests/x.rs` needs
//! a `mod x;` here (the root's `tests/layout.rs` fails until it has one).

mod closed_loop;
mod thrust;
