//! dnnctl-ingest's integration tests, one test binary (each file of `tests/` a module, as
//! the root crate's `tests/tests.rs`): a binary per file was linked once per file, the
//! workspace's slowest part of a warm build (docs/benchmarks.md). A new `tests/x.rs` needs
//! a `mod x;` here (the root's `tests/layout.rs` fails until it has one). The shared
//! helpers are declared once, below; the files `use crate::common` and the like.

/// dnnctl-logs' synthetic flights.
#[path = "../../dnnctl-logs/tests/common/mod.rs"]
mod common;
/// dnnctl-logs' shared MCAP flight of the readers' tests.
#[path = "../../dnnctl-logs/tests/scan/mod.rs"]
mod scan;

mod mutation;
mod properties;
mod reader_errors;
mod recoverable;
mod tracking;
