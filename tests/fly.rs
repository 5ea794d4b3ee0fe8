//! Tests of `dnnctl fly`: the output folder is created; same seed, same bytes; the training
//! set and a reference CSV are flown; bad arguments are refused with nothing written. (Its
//! MCAP and CSV read by Foxglove's decoder and polars: `tests/interop/fly.rs`.)

use std::fs;

use serde_json::Value;

use crate::util::*;

#[test]
fn the_output_folder_is_created() {
    let dir = tempdir();
    let out = dir.path().join("data/logs/circle_xy.mcap");
    fly_to(&out, &[]);
    assert!(out.is_file());
}

#[test]
fn same_seed_gives_the_same_bytes() {
    let dir = tempdir();
    for ext in ["mcap", "csv"] {
        let (a, b, c) = (
            dir.path().join(format!("a.{ext}")),
            dir.path().join(format!("b.{ext}")),
            dir.path().join(format!("c.{ext}")),
        );
        fly_to(&a, &[]);
        fly_to(&b, &[]);
        fly_seeded(&c, 8, &[]);
        assert_eq!(fs::read(&a).unwrap(), fs::read(&b).unwrap(), "{ext}");
        assert_ne!(fs::read(&a).unwrap(), fs::read(&c).unwrap(), "{ext}");
    }
}

#[test]
fn training_set_has_the_paper_flights_and_enough_steps() {
    let dir = tempdir();
    let out = ok(dnnctl()
        .args(["--quiet", "fly", "--training-set", "--json", "-o"])
        .arg(dir.path()));
    let summary: Value = serde_json::from_slice(&out.stdout).unwrap();
    let flights = summary.as_array().unwrap();
    let names: Vec<&str> = flights
        .iter()
        .map(|s| s["trajectory"].as_str().unwrap())
        .collect();
    for plane in ["xy", "xz", "yz"] {
        assert!(
            names.contains(&format!("circle-{plane}-r1-v1").as_str()),
            "{names:?}"
        );
        assert!(
            names.contains(&format!("eight-{plane}-a1-v1").as_str()),
            "{names:?}"
        );
    }
    let steps: f64 = flights.iter().map(|s| number(&s["control_steps"])).sum();
    assert!(steps >= 100_000.0, "{steps} control steps");
    assert!(flights.iter().all(|s| s["stop"]["reason"] == "finished"));
    assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 6);
}

#[test]
fn a_reference_csv_is_flown() {
    let dir = tempdir();
    let reference = dir.path().join("line.csv");
    let rows: String = (0..=200)
        .map(|k| format!("{},{},0,2\n", k as f64 * 0.1, 0.02 * k as f64))
        .collect();
    fs::write(&reference, format!("t_s,x_m,y_m,z_m\n{rows}")).unwrap();
    let out = ok(dnnctl()
        .args([
            "--quiet",
            "fly",
            "--duration",
            "25",
            "--json",
            "--reference",
        ])
        .arg(&reference)
        .arg("-o")
        .arg(dir.path().join("f.csv")));
    let summary: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary[0]["trajectory"], "line");
    assert!(number(&summary[0]["mae_m"]) < 0.3, "{summary}");
}

/// Every bad argument: clear error naming what and where, non-zero exit, nothing written, and
/// an existing output is left as it was.
#[test]
fn bad_arguments_are_refused_and_nothing_is_written() {
    let dir = tempdir();
    let out_path = dir.path().join("out.mcap");
    fs::write(&out_path, b"previous").unwrap();
    let write_ref = |name: &str, text: &str| {
        let p = dir.path().join(name);
        fs::write(&p, text).unwrap();
        p
    };
    let missing = write_ref("missing.csv", "t_s,x_m,y_m\n0,0,0\n1,1,1\n");
    let backwards = write_ref(
        "backwards.csv",
        "t_s,x_m,y_m,z_m\n0,0,0,2\n1,1,0,2\n0.5,2,0,2\n",
    );
    let nan = write_ref("nan.csv", "t_s,x_m,y_m,z_m\n0,0,0,2\n1,NaN,0,2\n");
    let short = write_ref("short.csv", "t_s,x_m,y_m,z_m\n0,0,0,2\n1,1\n");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec!["--trajectory".into(), "triangle".into()],
            "invalid value 'triangle'",
        ),
        (
            vec!["--speed".into(), "-1".into()],
            "--speed -1: must be in (0, 50] m/s",
        ),
        (
            vec!["--radius".into(), "0".into()],
            "--radius 0: must be in (0, 100] m",
        ),
        (
            vec!["--duration".into(), "-5".into()],
            "--duration -5.0: must be in (0, 1800] s",
        ),
        (
            vec!["--latency".into(), "5".into()],
            "--latency 5.0: must be in [0, 2] s",
        ),
        (
            vec!["--control-rate".into(), "300".into()],
            "must divide the physics rate",
        ),
        (
            vec!["--reference".into(), missing.display().to_string()],
            "missing column z_m",
        ),
        (
            vec!["--reference".into(), backwards.display().to_string()],
            "row 4: time 0.5 s does not increase",
        ),
        (
            vec!["--reference".into(), nan.display().to_string()],
            "row 3, column x_m: NaN is not a finite number",
        ),
        (
            vec!["--reference".into(), short.display().to_string()],
            "row 3",
        ),
        (
            vec![
                "--reference".into(),
                dir.path().join("none.csv").display().to_string(),
            ],
            "cannot open reference file",
        ),
    ];
    for (args, expected) in cases {
        let out = fails(dnnctl().args(["fly", "-o"]).arg(&out_path).args(&args));
        let err = stderr(&out);
        assert!(
            err.contains(expected),
            "{args:?}: expected {expected:?} in:\n{err}"
        );
        assert!(!err.contains("panicked"), "{err}");
        if args[0] == "--reference" && !expected.starts_with("cannot") {
            assert!(err.contains(&args[1]), "the error names the file: {err}");
        }
        assert_eq!(
            fs::read(&out_path).unwrap(),
            b"previous",
            "{args:?} touched the output"
        );
    }
    let leftovers: Vec<_> = fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(
        leftovers.len(),
        5,
        "temporary files left behind: {leftovers:?}"
    );
}
