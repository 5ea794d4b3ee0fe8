//! Tests of `dnnctl pretrain`.
