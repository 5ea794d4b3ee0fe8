//! A dataset rewritten by another tool (polars, so without the manifest dnnctl embeds) is
//! trained on only with its own manifest beside it: the copy of the original is refused.

use std::fs;

use crate::python::python;
use crate::util::*;

#[test]
fn a_dataset_without_an_embedded_manifest_needs_the_matching_copy() {
    // a dataset of an earlier dnnctl (no manifest in the Parquet metadata), made with polars
    let dir = tempdir();
    let dataset = small_dataset(dir.path());
    let old = dir.path().join("old.parquet");
    ok(python()
        .arg("-c")
        .arg("import polars as pl, sys; pl.read_parquet(sys.argv[1]).write_parquet(sys.argv[2])")
        .arg(&dataset)
        .arg(&old));
    fs::copy(dataset.with_extension("json"), old.with_extension("json")).unwrap();
    let model = dir.path().join("m.json");
    let o = fails(&mut pretrain_cmd(&old, &model));
    refused(
        &o,
        &["old.json", "belongs to another dataset", "ingest again"],
    );
    assert!(!model.exists());
}
