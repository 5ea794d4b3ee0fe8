//! The dataset files: written atomically, read back exactly by [`read_dataset`], and a bad
//! file (NaN, missing column) is an error naming the column and the row.

#[cfg(feature = "interop")]
#[path = "../../dnnctl-logs/tests/interop/mod.rs"]
mod interop;

use dnnctl_dataset::{read_dataset, write_dataset, AxisSamples, Manifest};

fn samples(n: usize, k: usize) -> AxisSamples {
    let mut a = AxisSamples::default();
    for i in 0..n {
        a.log.push(0);
        a.segment.push((i / 10) as u32);
        a.t_s.push(i as f64 * 0.01);
        let x = (i * (k + 1)) as f64 * 1e-3;
        a.inputs.push([x, x + 1.0, x + 2.0, -x, 0.5, 0.25]);
        a.targets.push(0.1 * x);
    }
    a
}

fn manifest() -> Manifest {
    Manifest {
        dnnctl_version: "test".into(),
        command_line: vec![],
        dataset_sha256: String::new(),
        samples_per_axis: 50,
        columns: vec![],
        logs: vec![],
        axes: Default::default(),
        gap_periods: 4.0,
        derivative_half_window_periods: 2.5,
        segments: 5,
        control_rate_hz: Some(100.0),
        z_command: None,
    }
}

#[test]
fn round_trip_and_bad_values() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sub/ds.parquet");
    let axes = [samples(50, 0), samples(50, 1), samples(50, 2)];
    let mut m = manifest();
    write_dataset(&path, &axes, &["log0".into()], &mut m).unwrap();
    let d = read_dataset(&path).unwrap();
    assert_eq!(d.axes, axes);
    assert_eq!(d.sha256, m.dataset_sha256);
    assert_eq!(d.manifest, m);
    assert_eq!(d.log_names, vec!["log0".to_string()]);

    let mut bad = axes.clone();
    bad[1].inputs[7][4] = f64::NAN;
    let p2 = dir.path().join("nan.parquet");
    write_dataset(&p2, &bad, &["log0".into()], &mut manifest()).unwrap();
    let e = read_dataset(&p2).unwrap_err().to_string();
    assert!(e.contains("column de1, row 57"), "{e}");
}

/// A column dropped by another tool (polars, feature `interop`).
#[cfg(feature = "interop")]
#[test]
fn a_column_dropped_by_polars_is_named() {
    use dnnctl_dataset::manifest_path;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sub/ds.parquet");
    let axes = [samples(50, 0), samples(50, 1), samples(50, 2)];
    write_dataset(&path, &axes, &["log0".into()], &mut manifest()).unwrap();
    let p3 = dir.path().join("drop.parquet");
    let code = "import polars as pl, sys; pl.read_parquet(sys.argv[1]).drop('e2').write_parquet(sys.argv[2])";
    interop::run_python(&[
        "-c".as_ref(),
        code.as_ref(),
        path.as_os_str(),
        p3.as_os_str(),
    ]);
    std::fs::copy(manifest_path(&path), manifest_path(&p3)).unwrap();
    // the rewritten file embeds no manifest, and the copied one is not its own
    let e = read_dataset(&p3).unwrap_err().to_string();
    assert!(e.contains("belongs to another dataset"), "{e}");
    // with a manifest that records the file's hash, the missing column is named
    let mut m3: dnnctl_dataset::Manifest =
        serde_json::from_slice(&std::fs::read(manifest_path(&p3)).unwrap()).unwrap();
    m3.dataset_sha256 = dnnctl_dataset::sha256_hex(&std::fs::read(&p3).unwrap());
    std::fs::write(manifest_path(&p3), serde_json::to_vec(&m3).unwrap()).unwrap();
    let e = read_dataset(&p3).unwrap_err().to_string();
    assert!(e.contains("column e2: missing column"), "{e}");
}
