//! The sanity check a model file's parameters get on load, beside the shape checks of
//! [`crate::model`]: every weight and bias finite and of a magnitude training produces.
//!
//! Why: JSON cannot hold NaN, but it can hold `1e308`, and such a weight was flown without a
//! word (issue 9). The nets' inputs are scaled to about `[-1, 1]` and `tanh` saturates beyond
//! about 20, so a weight of [`MAX_PARAM_MAGNITUDE`] turns a neuron into a step at a
//! millionth of the input range, and the linear output layer multiplies it further: the net
//! no longer means anything. Training (BFGS on normalized squared error, from a uniform
//! `[-1, 1]` start) stays far below it.

use std::path::Path;

use crate::error::NnError;
use crate::model::AxisModel;

/// Largest magnitude of a weight or bias in a model file.
pub const MAX_PARAM_MAGNITUDE: f64 = 1e6;

impl AxisModel {
    /// The first weight or bias that is non-finite or larger than [`MAX_PARAM_MAGNITUDE`],
    /// as an error naming the file, axis, layer and index. Shapes are checked before.
    pub fn check_parameters(&self, path: &Path) -> Result<(), NnError> {
        let bad = |layer: usize, index: String, value: f64| NnError::BadParameter {
            path: path.to_path_buf(),
            axis: self.axis.clone(),
            layer,
            index,
            value,
        };
        let ok = |v: f64| v.is_finite() && v.abs() <= MAX_PARAM_MAGNITUDE;
        for (l, layer) in self.layers.iter().enumerate() {
            for (j, row) in layer.weights.iter().enumerate() {
                if let Some((i, &v)) = row.iter().enumerate().find(|(_, v)| !ok(**v)) {
                    return Err(bad(l, format!("weights[{j}][{i}]"), v));
                }
            }
            if let Some((j, &v)) = layer.biases.iter().enumerate().find(|(_, v)| !ok(**v)) {
                return Err(bad(l, format!("biases[{j}]"), v));
            }
        }
        Ok(())
    }
}
