//! Tests of `dnnctl pretrain`: a short simulated flight, ingested, pretrained twice with the
//! same seed (byte-identical model files), the JSON summary, and the errors bad input gives.

use crate::util::{dnnctl, fails, ok, small_dataset, stderr, tempdir};

#[test]
fn pretrain_is_deterministic_and_summarizes() {
    let dir = tempdir();
    let dataset = small_dataset(dir.path());
    let run = |out: &str| {
        let path = dir.path().join(out);
        let o = ok(dnnctl()
            .args([
                "pretrain",
                "--quiet",
                "--json",
                "--max-iters",
                "40",
                "--dataset",
            ])
            .arg(&dataset)
            .arg("-o")
            .arg(&path));
        (path, o)
    };
    let (p1, o1) = run("models/a.json");
    let (p2, _) = run("models/b.json");
    let (b1, b2) = (std::fs::read(&p1).unwrap(), std::fs::read(&p2).unwrap());
    assert_eq!(b1, b2, "same seed and data must give the same bytes");

    let summary: serde_json::Value = serde_json::from_slice(&o1.stdout).unwrap();
    let axes = summary["axes"].as_array().unwrap();
    assert_eq!(axes.len(), 3);
    for a in axes {
        assert_eq!(a["samples"], 3000);
        assert!(a["iterations"].as_u64().unwrap() > 0);
        let nse = a["train_nse"].as_f64().unwrap();
        assert!(nse < a["initial_nse"].as_f64().unwrap(), "{a}");
        assert!(nse < 0.05, "{a}");
    }

    // The model file: format, version, the dataset checksum, the control signs.
    let model: serde_json::Value = serde_json::from_slice(&b1).unwrap();
    assert_eq!(model["format"], "dnnctl-dnn0");
    assert_eq!(model["format_version"], 1);
    assert_eq!(model["dataset_sha256"], summary["dataset_sha256"]);
    let signs: Vec<f64> = model["axes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a["control"]["sign"].as_f64().unwrap())
        .collect();
    assert_eq!(
        signs,
        [1.0, -1.0, 1.0],
        "roll has the negative control direction"
    );
    assert!(dnnctl_nn::ModelFile::load(&p1).is_ok());

    // Another seed, another model.
    let p3 = dir.path().join("models/c.json");
    ok(dnnctl()
        .args([
            "pretrain",
            "--quiet",
            "--max-iters",
            "40",
            "--seed",
            "9",
            "--hidden",
            "4,3",
        ])
        .arg("--dataset")
        .arg(&dataset)
        .arg("-o")
        .arg(&p3));
    let m3 = dnnctl_nn::ModelFile::load(&p3).unwrap();
    assert_eq!(m3.axes[0].hidden, [4, 3]);
    assert_ne!(std::fs::read(&p3).unwrap(), b1);
}

#[test]
fn bad_input_is_a_clear_error_and_writes_nothing() {
    let dir = tempdir();
    let out = dir.path().join("models/dnn0.json");
    let o = fails(
        dnnctl()
            .args(["pretrain", "--quiet", "--dataset"])
            .arg(dir.path().join("missing.parquet"))
            .arg("-o")
            .arg(&out),
    );
    assert!(stderr(&o).contains("missing.parquet"), "{}", stderr(&o));
    assert!(!out.exists());

    let garbage = dir.path().join("garbage.parquet");
    std::fs::write(&garbage, b"not parquet").unwrap();
    std::fs::write(dir.path().join("garbage.json"), b"{}").unwrap();
    let o = fails(
        dnnctl()
            .args(["pretrain", "--quiet", "--dataset"])
            .arg(&garbage)
            .arg("-o")
            .arg(&out),
    );
    assert!(stderr(&o).contains("garbage"), "{}", stderr(&o));
    assert!(!out.exists());

    let o = fails(
        dnnctl()
            .args(["pretrain", "--quiet", "--hidden", "6,0", "--dataset"])
            .arg(&garbage)
            .arg("-o")
            .arg(&out),
    );
    assert!(!stderr(&o).is_empty());
    assert!(!out.exists());
}
