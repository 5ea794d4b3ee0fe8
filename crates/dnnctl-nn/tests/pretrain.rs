//! Pretraining on synthetic PID-like data: accuracy, determinism, validation split, model
//! files, and the errors bad input must give.

use dnnctl_nn::model::{AxisModel, ControlMeta, ModelFile};
use dnnctl_nn::train::{train_axes, train_axis, AxisData, Optimizer, TrainConfig};
use dnnctl_nn::{NnError, ScalingMethod};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// A PID-like axis: errors from a few damped oscillations (one per segment), command
/// `u = kp e0 + kd de0 + noise`.
struct Synth {
    inputs: Vec<[f64; 6]>,
    targets: Vec<f64>,
    segments: Vec<u32>,
}

fn synth(rows_per_segment: usize, segments: u32, kp: f64, kd: f64, seed: u64) -> Synth {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0, 0.01).unwrap();
    let mut s = Synth {
        inputs: vec![],
        targets: vec![],
        segments: vec![],
    };
    let dt = 0.01;
    for seg in 0..segments {
        let (f, a, ph) = (0.3 + 0.2 * seg as f64, 0.5 + 0.1 * seg as f64, seg as f64);
        let e = |t: f64| a * (2.0 * std::f64::consts::PI * f * t + ph).sin() * (-0.05 * t).exp();
        let de = |t: f64| (e(t + 1e-4) - e(t - 1e-4)) / 2e-4;
        for k in 0..rows_per_segment {
            let t = k as f64 * dt;
            let x = [
                e(t),
                e(t - dt),
                e(t - 2.0 * dt),
                de(t),
                de(t - dt),
                de(t - 2.0 * dt),
            ];
            s.targets
                .push(kp * x[0] + kd * x[3] + noise.sample(&mut rng));
            s.inputs.push(x);
            s.segments.push(seg);
        }
    }
    s
}

impl Synth {
    fn data<'a>(&'a self, name: &'a str) -> AxisData<'a> {
        AxisData {
            name,
            inputs: &self.inputs,
            targets: &self.targets,
            segments: &self.segments,
        }
    }
}

fn quick() -> TrainConfig {
    TrainConfig {
        max_iterations: 150,
        ..TrainConfig::default()
    }
}

#[test]
fn learns_a_pid_like_law_with_validation_on_held_out_segments() {
    let s = synth(1500, 5, 2.0, 0.6, 1);
    let t = train_axis(&s.data("x"), &quick(), 0, None).unwrap();
    let r = &t.record;
    assert_eq!(r.validation_segments.len(), 1);
    assert_eq!(r.validation_rows, 1500);
    assert_eq!(r.train_rows, 6000);
    assert!(r.initial_nse > r.train_nse);
    assert!(r.train_nse < 2e-3, "train NSE {}", r.train_nse);
    let v = r.validation_nse.unwrap();
    assert!(v < 5e-3, "validation NSE {v}");
    assert!(r.iterations > 0 && r.best_iteration <= r.iterations);
    assert!(r.evaluations >= r.iterations);
}

#[test]
fn same_seed_same_bytes_other_seed_other_bytes() {
    let s = synth(800, 4, 2.0, 0.6, 2);
    let meta = ControlMeta::from_data(&s.inputs, &s.targets, Some(0.35)); // a plausible limit (the data command up to 3 rad)
    let file = |seed: u64| {
        let cfg = TrainConfig {
            seed,
            max_iterations: 60,
            ..TrainConfig::default()
        };
        let axes = [s.data("x"), s.data("y"), s.data("z")];
        let trained = train_axes(&axes, &cfg, None, 0).unwrap();
        let models = trained
            .iter()
            .zip(["x", "y", "z"])
            .map(|(t, a)| AxisModel::new(a, &t.net, meta.clone(), t.record.clone()))
            .collect();
        ModelFile::new(Some("ab".repeat(32)), seed, models)
    };
    // One after another gives the same nets as all at once.
    let cfg = TrainConfig {
        seed: 7,
        max_iterations: 60,
        ..TrainConfig::default()
    };
    let axes = [s.data("x"), s.data("y")];
    let seq = train_axes(&axes, &cfg, None, 1).unwrap();
    let par = train_axes(&axes, &cfg, None, 2).unwrap();
    for (a, b) in seq.iter().zip(&par) {
        assert_eq!(a.net.params(), b.net.params());
    }
    // Sharding one axis's loss over threads gives the same nets too.
    for threads in [2, 3, 8] {
        let cfg = TrainConfig {
            threads,
            ..cfg.clone()
        };
        let sharded = train_axes(&axes, &cfg, None, 1).unwrap();
        for (a, b) in seq.iter().zip(&sharded) {
            assert_eq!(a.net.params(), b.net.params(), "{threads} threads");
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let (p1, p2) = (dir.path().join("a.json"), dir.path().join("b.json"));
    file(7).save(&p1).unwrap();
    file(7).save(&p2).unwrap();
    let (b1, b2) = (std::fs::read(&p1).unwrap(), std::fs::read(&p2).unwrap());
    assert_eq!(b1, b2);
    assert_ne!(file(8).to_json().unwrap().as_bytes(), &b1[..]);
    // The three axes of one seed get different random starts.
    let m = ModelFile::load(&p1).unwrap();
    assert_ne!(m.axes[0].layers, m.axes[1].layers);
    // No temporary file is left behind.
    let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(names.len(), 2);
}

#[test]
fn model_file_round_trips_and_predicts_the_same() {
    let s = synth(600, 3, 1.5, 0.4, 3);
    let t = train_axis(&s.data("x"), &quick(), 0, None).unwrap();
    let meta = ControlMeta::from_data(&s.inputs, &s.targets, Some(0.35));
    assert_eq!(meta.sign, 1.0);
    let m = ModelFile::new(
        None,
        0,
        vec![AxisModel::new("x", &t.net, meta, t.record.clone())],
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sub/dnn0.json");
    m.save(&path).unwrap();
    let back = ModelFile::load(&path).unwrap();
    assert_eq!(back, m);
    let net = &back.nets(&path).unwrap()[0];
    let (mut w1, mut w2) = (t.net.workspace(), net.workspace());
    for x in s.inputs.iter().step_by(37) {
        assert_eq!(t.net.predict(x, &mut w1), net.predict(x, &mut w2));
    }
}

#[test]
fn wrong_version_and_shapes_are_clear_errors() {
    let s = synth(300, 2, 1.0, 0.2, 4);
    let t = train_axis(&s.data("x"), &quick(), 0, None).unwrap();
    let meta = ControlMeta::from_data(&s.inputs, &s.targets, Some(0.35)); // a plausible limit (the data command up to 3 rad)
    let m = ModelFile::new(
        None,
        0,
        vec![AxisModel::new("x", &t.net, meta, t.record.clone())],
    );
    let path = std::path::Path::new("m.json");

    let mut v: serde_json::Value = serde_json::from_str(&m.to_json().unwrap()).unwrap();
    v["format_version"] = 2.into();
    let err = ModelFile::from_slice(v.to_string().as_bytes(), path).unwrap_err();
    assert!(matches!(
        err,
        NnError::FormatVersion {
            found: 2,
            expected: 1,
            ..
        }
    ));
    assert!(err.to_string().contains("version 2"), "{err}");

    let mut v: serde_json::Value = serde_json::from_str(&m.to_json().unwrap()).unwrap();
    v["axes"][0]["hidden"] = serde_json::json!([6, 5]);
    let err = ModelFile::from_slice(v.to_string().as_bytes(), path).unwrap_err();
    assert!(matches!(err, NnError::Shape { .. }), "{err}");
    assert!(err.to_string().contains("axis x"), "{err}");

    let mut v: serde_json::Value = serde_json::from_str(&m.to_json().unwrap()).unwrap();
    v["axes"][0]["layers"][1]["weights"][2] = serde_json::json!([1.0, 2.0]);
    let err = ModelFile::from_slice(v.to_string().as_bytes(), path).unwrap_err();
    assert!(err.to_string().contains("layer 1, neuron 2"), "{err}");

    let err = ModelFile::from_slice(b"{\"format\": \"something-else\"}", path).unwrap_err();
    assert!(err.to_string().contains("something-else"), "{err}");
    let err = ModelFile::from_slice(b"not json", path).unwrap_err();
    assert!(matches!(err, NnError::Parse { .. }));
    let err = ModelFile::load(std::path::Path::new("/nonexistent/dnn0.json")).unwrap_err();
    assert!(matches!(err, NnError::Io { .. }));
}

#[test]
fn bad_data_is_a_clear_error() {
    let mut s = synth(200, 2, 1.0, 0.2, 5);
    s.inputs[17][4] = f64::NAN;
    let err = train_axis(&s.data("y"), &quick(), 1, None).unwrap_err();
    assert_eq!(
        err.to_string(),
        "axis y: column de1, row 17 is NaN or infinite"
    );
    s.inputs[17][4] = 0.0;
    s.targets[3] = f64::INFINITY;
    let err = train_axis(&s.data("y"), &quick(), 1, None).unwrap_err();
    assert!(err.to_string().contains("column u, row 3"), "{err}");
    s.targets.iter_mut().for_each(|t| *t = 0.5);
    let err = train_axis(&s.data("y"), &quick(), 1, None).unwrap_err();
    assert!(matches!(err, NnError::ConstantTarget { .. }), "{err}");
    s.targets.pop();
    assert!(matches!(
        train_axis(&s.data("y"), &quick(), 1, None).unwrap_err(),
        NnError::LengthMismatch { .. }
    ));
    let bad = TrainConfig {
        hidden: vec![],
        ..quick()
    };
    let s = synth(200, 2, 1.0, 0.2, 5);
    assert!(matches!(
        train_axis(&s.data("y"), &bad, 1, None).unwrap_err(),
        NnError::InvalidConfig(_)
    ));
}

#[test]
fn options_lbfgs_mean_std_l2_time_limit_no_validation() {
    let s = synth(800, 3, 2.0, 0.6, 6);
    let cfg = TrainConfig {
        optimizer: Optimizer::Lbfgs { memory: 10 },
        scaling: ScalingMethod::MeanStandardDeviation,
        l2: 1e-4,
        validation_fraction: 0.0,
        hidden: vec![8, 4, 3],
        ..quick()
    };
    let t = train_axis(&s.data("z"), &cfg, 2, None).unwrap();
    assert!(t.record.validation_nse.is_none());
    assert!(t.record.train_nse < 0.02, "{}", t.record.train_nse);
    let cfg = TrainConfig {
        time_limit: Some(std::time::Duration::from_millis(1)),
        max_iterations: 100_000,
        ..quick()
    };
    let t = train_axis(&s.data("z"), &cfg, 2, None).unwrap();
    assert_eq!(t.record.termination, dnnctl_nn::Termination::TimeLimit);
}

#[test]
fn runs_to_convergence_without_error() {
    // A target the net represents exactly (one tanh neuron between affine maps): BFGS
    // drives the loss to rounding level and then runs out of descent directions long
    // before 1000 iterations; that must end as converged, not as an error.
    let mut s = synth(200, 2, 1.0, 0.0, 7);
    s.targets = s
        .inputs
        .iter()
        .map(|x| 0.8 * (1.5 * x[0] - 0.2 * x[3]).tanh() + 0.1)
        .collect();
    let cfg = TrainConfig {
        hidden: vec![1],
        validation_fraction: 0.0,
        max_iterations: 1000,
        tolerance_grad: 0.0,
        tolerance_cost: 0.0,
        ..TrainConfig::default()
    };
    let t = train_axis(&s.data("x"), &cfg, 0, None).unwrap();
    assert!(t.record.iterations < 1000, "{:?}", t.record);
    assert!(t.record.train_nse < 1e-20, "{:?}", t.record);
    assert!(
        matches!(
            t.record.termination,
            dnnctl_nn::Termination::Converged | dnnctl_nn::Termination::ConvergedNoDescent
        ),
        "{:?}",
        t.record.termination
    );
}

/// Issue 9: a weight of 1e308 (or one no training produces) was flown without a word; the
/// loader refuses it, naming the file, axis, layer and index.
#[test]
fn absurd_parameters_are_refused_with_their_place() {
    let s = synth(300, 2, 1.0, 0.2, 4);
    let t = train_axis(&s.data("z"), &quick(), 2, None).unwrap();
    let meta = ControlMeta::from_data(&s.inputs, &s.targets, Some(0.35)); // a plausible limit (the data command up to 3 rad)
    let m = ModelFile::new(None, 0, vec![AxisModel::new("z", &t.net, meta, t.record)]);
    let path = std::path::Path::new("models/odd.json");
    let largest = m.axes[0]
        .layers
        .iter()
        .flat_map(|l| l.weights.iter().flatten().chain(&l.biases))
        .fold(0.0f64, |a, w| a.max(w.abs()));
    assert!(
        largest < dnnctl_nn::param_check::MAX_PARAM_MAGNITUDE * 1e-3,
        "a trained net is far below the limit: {largest}"
    );
    for (layer, place, value, index) in [
        (0, "weights", 1e308, "weights[3][5]"),
        (1, "weights", -2e6, "weights[3][5]"),
        (2, "biases", 1e7, "biases[0]"),
    ] {
        let mut v: serde_json::Value = serde_json::from_str(&m.to_json().unwrap()).unwrap();
        let l = &mut v["axes"][0]["layers"][layer];
        if place == "weights" {
            l["weights"][3][5] = serde_json::json!(value);
        } else {
            l["biases"][0] = serde_json::json!(value);
        }
        let err = ModelFile::from_slice(v.to_string().as_bytes(), path).unwrap_err();
        assert!(
            matches!(err, NnError::BadParameter { layer: l, .. } if l == layer),
            "{err}"
        );
        let msg = err.to_string();
        for part in [
            "models/odd.json",
            "axis z",
            &format!("layer {layer}"),
            index,
        ] {
            assert!(msg.contains(part), "{part:?} in {msg}");
        }
    }
}

#[test]
fn training_options_out_of_range_are_named() {
    use dnnctl_nn::train::{time_limit, ModelOptions};
    let d = quick;
    let cases = [
        (
            TrainConfig {
                max_iterations: 0,
                random_search_iterations: 0,
                ..d()
            },
            "max_iterations",
            "1 to 1000000",
        ),
        (
            TrainConfig {
                max_iterations: u64::MAX,
                ..d()
            },
            "max_iterations",
            "1 to 1000000",
        ),
        (
            TrainConfig {
                random_search_iterations: usize::MAX,
                ..d()
            },
            "random_search_iterations",
            "0 to 1000000",
        ),
        (
            TrainConfig {
                l2: f64::NAN,
                ..d()
            },
            "l2",
            "[0, 1000]",
        ),
        (
            TrainConfig {
                validation_fraction: f64::NAN,
                ..d()
            },
            "validation_fraction",
            "[0, 1)",
        ),
        (
            TrainConfig {
                tolerance_grad: f64::INFINITY,
                ..d()
            },
            "tolerance_grad",
            ">= 0",
        ),
        (TrainConfig { threads: 0, ..d() }, "threads", "at least 1"),
        (
            TrainConfig {
                optimizer: Optimizer::Lbfgs { memory: 0 },
                ..d()
            },
            "lbfgs_memory",
            "1 to 100",
        ),
        (
            TrainConfig {
                hidden: vec![100, 100],
                ..d()
            },
            "hidden",
            "6000 parameters for BFGS",
        ),
        (
            TrainConfig {
                hidden: vec![4096, 4096],
                optimizer: Optimizer::Lbfgs { memory: 5 },
                ..d()
            },
            "hidden",
            "100000 parameters",
        ),
    ];
    for (c, setting, range) in cases {
        match c.check() {
            Err(NnError::OutOfRange {
                setting: s,
                requirement,
                ..
            }) => {
                assert_eq!(s, setting);
                assert!(requirement.contains(range), "{setting}: {requirement}");
            }
            other => panic!("{setting}: {other:?}"),
        }
    }
    assert!(quick().check().is_ok());
    assert!(time_limit(1e30).is_err() && time_limit(0.0).is_err() && time_limit(f64::NAN).is_err());
    assert!(time_limit(3600.0).is_ok());
    let ok = ModelOptions {
        tilt_limit_deg: 25.0,
        vz_limit_m_s: 1.0,
        fuzzy_e_scale_m: 0.5,
        fuzzy_edot_scale_m_s: 1.0,
    };
    assert!(ok.validate().is_ok());
    let e = ModelOptions {
        tilt_limit_deg: 1000.0,
        ..ok
    }
    .validate()
    .unwrap_err();
    assert!(
        e.to_string()
            .contains("tilt_limit_deg 1000: must be in (0, 60] degrees"),
        "{e}"
    );
    let e = ModelOptions {
        vz_limit_m_s: f64::NAN,
        ..ok
    }
    .validate()
    .unwrap_err();
    assert!(e.to_string().contains("vz_limit"), "{e}");
}
