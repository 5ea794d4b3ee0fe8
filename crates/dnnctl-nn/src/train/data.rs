//! The first stage of training: the data's check (lengths, finite values), the validation
//! split by whole segments (neighbouring samples of one flight are nearly identical, so a
//! random row split would leak), the scaling statistics from the training rows, and the
//! scaled batches the loss is computed on.

use std::collections::BTreeSet;
use std::sync::Arc;

use rand::Rng;

use crate::batch::Batch;
use crate::error::NnError;
use crate::net::{Layout, Net, INPUTS, INPUT_NAMES};
use crate::scaling::Scaling;

use super::{rng, AxisData, TrainConfig};

/// Fewest training rows a net is trained on.
const MIN_TRAIN_ROWS: usize = 10;

/// One axis's data split and scaled, ready for the loss.
pub(super) struct Prepared {
    pub train_rows: usize,
    pub validation_rows: usize,
    /// The held-out segments, sorted.
    pub validation_segments: Vec<u32>,
    pub input_scaling: Scaling,
    pub output_scaling: Scaling,
    pub train: Arc<Batch>,
    /// `None` when no segment is held out.
    pub validation: Option<Arc<Batch>>,
}

/// Checks `data`, splits it by segment with the generator stream of `axis`, fits the
/// scaling on the training rows and makes the batches.
pub(super) fn prepare(
    data: &AxisData<'_>,
    config: &TrainConfig,
    layout: &Layout,
    axis: usize,
) -> Result<Prepared, NnError> {
    check_data(data)?;
    let name = data.name.to_string();
    let validation_segments = validation_segments(data, config, axis);
    let is_val = |r: usize| validation_segments.binary_search(&data.segments[r]).is_ok();
    let train_rows: Vec<usize> = (0..data.targets.len()).filter(|&r| !is_val(r)).collect();
    let val_rows: Vec<usize> = (0..data.targets.len()).filter(|&r| is_val(r)).collect();
    if train_rows.len() < MIN_TRAIN_ROWS {
        return Err(NnError::TooFewRows {
            axis: name,
            rows: train_rows.len(),
            needed: MIN_TRAIN_ROWS,
        });
    }

    let input_scaling = Scaling::fit(config.scaling, train_rows.len(), INPUTS, |r, c| {
        data.inputs[train_rows[r]][c]
    });
    let output_scaling = Scaling::fit(config.scaling, train_rows.len(), 1, |r, _| {
        data.targets[train_rows[r]]
    });
    let (oa, _) = output_scaling.affine(0);
    if oa == 0.0 {
        return Err(NnError::ConstantTarget { axis: name });
    }
    // A net with placeholder parameters, used for its scaling maps.
    let scaler = Net::new(
        layout.clone(),
        vec![0.0; layout.n_params()],
        input_scaling.clone(),
        output_scaling.clone(),
    )?;
    let make_batch = |rows: &[usize]| {
        Batch::new(rows.iter().map(|&r| {
            (
                scaler.scale_input(&data.inputs[r]),
                scaler.scale_output(data.targets[r]),
            )
        }))
    };
    let train = Arc::new(make_batch(&train_rows));
    let validation = (!val_rows.is_empty()).then(|| Arc::new(make_batch(&val_rows)));
    if train.denominator() <= 0.0 {
        return Err(NnError::ConstantTarget { axis: name });
    }
    Ok(Prepared {
        train_rows: train_rows.len(),
        validation_rows: val_rows.len(),
        validation_segments,
        input_scaling,
        output_scaling,
        train,
        validation,
    })
}

/// The segments held out for validation, sorted: `validation_fraction` of them (at least
/// one, and at least one left to train on), or none with fewer than two segments; chosen
/// by a Fisher-Yates shuffle with the seeded generator.
fn validation_segments(data: &AxisData<'_>, config: &TrainConfig, axis: usize) -> Vec<u32> {
    let mut split_rng = rng(config.seed, axis, 1);
    let segments: BTreeSet<u32> = data.segments.iter().copied().collect();
    let mut seg_list: Vec<u32> = segments.into_iter().collect();
    let n_val = if seg_list.len() >= 2 && config.validation_fraction > 0.0 {
        ((config.validation_fraction * seg_list.len() as f64).round() as usize)
            .clamp(1, seg_list.len() - 1)
    } else {
        0
    };
    for i in (1..seg_list.len()).rev() {
        let j = split_rng.random_range(0..=i);
        seg_list.swap(i, j);
    }
    let mut val_segments: Vec<u32> = seg_list[..n_val].to_vec();
    val_segments.sort_unstable();
    val_segments
}

fn check_data(d: &AxisData<'_>) -> Result<(), NnError> {
    let n = d.inputs.len();
    if d.targets.len() != n || d.segments.len() != n {
        return Err(NnError::LengthMismatch {
            axis: d.name.to_string(),
            inputs: n,
            targets: d.targets.len(),
            segments: d.segments.len(),
        });
    }
    for (r, (x, t)) in d.inputs.iter().zip(d.targets).enumerate() {
        for (c, v) in x.iter().enumerate() {
            if !v.is_finite() {
                return Err(NnError::NonFinite {
                    axis: d.name.to_string(),
                    column: INPUT_NAMES[c].to_string(),
                    row: r,
                });
            }
        }
        if !t.is_finite() {
            return Err(NnError::NonFinite {
                axis: d.name.to_string(),
                column: "u".to_string(),
                row: r,
            });
        }
    }
    Ok(())
}
