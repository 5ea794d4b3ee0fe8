//! dnnctl-nn's integration tests, one test binary (each file of `tests/` a module, as in
//! every crate of the workspace and the root crate's `tests/tests.rs`). A new `tests/x.rs`
//! needs a `mod x;` here (the root's `tests/layout.rs` fails until it has one).

/// The counting global allocator of dnnctl-online's allocation test, this binary's
/// allocator (it counts only the thread inside `counted`, so the other tests of the binary
/// do not disturb `no_alloc`).
#[path = "../../dnnctl-online/tests/counting/mod.rs"]
mod counting;

mod no_alloc;
mod pretrain;
