//! dnnctl-ident's integration tests, one test binary (each file of `tests/` a module, as in
//! every crate of the workspace and the root crate's `tests/tests.rs`). A new `tests/x.rs`
//! needs a `mod x;` here (the root's `tests/layout.rs` fails until it has one).

mod recovery;
