//! Tests of `dnnctl ingest`.
