//! dnnctl-ffi's integration tests, one test binary (each file of `tests/` a module, as the
//! root crate's `tests/tests.rs`): a binary per file was linked once per file, the
//! workspace's slowest part of a warm build (docs/benchmarks.md). A new `tests/x.rs` needs
//! a `mod x;` here (the root's `tests/layout.rs` fails until it has one). The shared
//! helpers are declared once, below; the files `use crate::common` and the like.

/// The model fixture and the errors sequence (`common/`), also the bench's.
mod common;
/// The counting global allocator of dnnctl-online's allocation test, this binary's
/// allocator (it counts only the thread inside `counted`, so the other tests do not disturb
/// `no_alloc_flight`).
#[path = "../../dnnctl-online/tests/counting/mod.rs"]
mod counting;
/// The node loop around the C library (`node_loop/`).
mod node_loop;

mod abi;
mod abi_ahead;
mod abi_faults;
mod header;
mod no_alloc_flight;
mod station;
mod station_thrust;
