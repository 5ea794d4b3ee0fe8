//! A small DNN0 model file trained here (three PID-like axes on synthetic errors, a few BFGS
//! iterations) and a 120 s sequence of errors at 100 Hz for the ABI's tests and bench.

use dnnctl_nn::model::{AxisModel, ControlMeta, ModelFile};
use dnnctl_nn::train::{train_axis, AxisData, TrainConfig};

/// The model file's JSON text.
pub fn model_json() -> String {
    let axes = [("x", 1.0), ("y", -1.0), ("z", 1.0)]
        .iter()
        .enumerate()
        .map(|(a, &(name, sign))| {
            let inputs: Vec<[f64; 6]> = (0..600)
                .map(|i| {
                    let t = i as f64 * 0.05 + a as f64;
                    let e = |d: f64| 0.4 * (t - d).sin();
                    let de = |d: f64| 0.4 * (t - d).cos();
                    [e(0.0), e(0.05), e(0.1), de(0.0), de(0.05), de(0.1)]
                })
                .collect();
            let targets: Vec<f64> = inputs
                .iter()
                .map(|x| sign * (0.5 * x[0] + 0.2 * x[3]))
                .collect();
            let segments: Vec<u32> = (0..600).map(|i| i / 100).collect();
            let data = AxisData {
                name,
                inputs: &inputs,
                targets: &targets,
                segments: &segments,
            };
            let config = TrainConfig {
                max_iterations: 30,
                random_search_iterations: 5,
                ..TrainConfig::default()
            };
            let trained = train_axis(&data, &config, a, None).expect("training");
            let control = ControlMeta::from_data(&inputs, &targets, Some(0.35));
            AxisModel::new(name, &trained.net, control, trained.record)
        })
        .collect();
    ModelFile::new(None, 0, axes).to_json().expect("model JSON")
}

/// 120 s at 100 Hz of heading-frame errors and rates that leave the training range at
/// times (so the guards have work).
pub fn errors_120s() -> Vec<([f64; 3], [f64; 3])> {
    (0..12_000)
        .map(|k| {
            let t = k as f64 * 0.01;
            let s = 1.0 + 0.5 * (0.05 * t).sin();
            let e = [
                0.3 * s * (1.1 * t).sin(),
                0.25 * s * (0.9 * t).cos(),
                0.1 * (0.5 * t).sin(),
            ];
            let de = [
                0.33 * s * (1.1 * t).cos(),
                -0.225 * s * (0.9 * t).sin(),
                0.05 * (0.5 * t).cos(),
            ];
            (e, de)
        })
        .collect()
}
