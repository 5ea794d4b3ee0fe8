//! dnnctl-logs' integration tests, one test binary (each file of `tests/` a module, as the
//! root crate's `tests/tests.rs`): a binary per file was linked once per file, the
//! workspace's slowest part of a warm build (docs/benchmarks.md). A new `tests/x.rs` needs
//! a `mod x;` here (the root's `tests/layout.rs` fails until it has one). The shared
//! helpers are declared once, below; the files `use crate::common` and the like. The tests
//! that run third-party readers in Python are built with the feature `interop` only
//! (scripts/test.sh turns it on), as `required-features` built their binary.

/// Synthetic flights (`common/`).
mod common;
/// The interop Python (`interop/`).
#[cfg(feature = "interop")]
mod interop;
/// The shared MCAP flight of the readers' tests (`scan/`).
mod scan;

mod corrupt_mcap;
mod fixtures;
mod mcap_conformance;
mod recoverable_damage;
#[cfg(feature = "interop")]
mod writer_interop;
mod writers;
