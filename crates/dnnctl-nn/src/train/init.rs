//! The second stage of training: OpenNN's random search for a start (100 iterations from a
//! uniform `[-1, 1]` start, unit random directions, step 1.0 shrunk by 0.9 every 10
//! iterations, a step kept only when it lowers the loss).

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::batch::{sse, Batch, Scratch};
use crate::error::NnError;
use crate::net::Layout;

use super::TrainConfig;

/// OpenNN's random search (see the module docs). Returns the best parameters found.
pub(super) fn random_search(
    layout: &Layout,
    batch: &Batch,
    config: &TrainConfig,
    scratch: &mut Scratch,
    rng: &mut ChaCha8Rng,
    name: &str,
) -> Result<Vec<f64>, NnError> {
    let n = layout.n_params();
    let penalty = |p: &[f64]| config.l2 * p.iter().map(|w| w * w).sum::<f64>();
    let loss =
        |p: &[f64], s: &mut Scratch| sse(layout, p, batch, s) / batch.denominator() + penalty(p);
    let mut best: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..=1.0)).collect();
    let mut best_loss = loss(&best, scratch);
    let mut trial = vec![0.0; n];
    let mut dir = vec![0.0; n];
    let mut step = 1.0;
    for it in 0..config.random_search_iterations {
        if it > 0 && it % 10 == 0 {
            step *= 0.9;
        }
        dir.iter_mut()
            .for_each(|d| *d = rng.random_range(-1.0..=1.0));
        let norm = dir.iter().map(|d| d * d).sum::<f64>().sqrt();
        if norm == 0.0 {
            continue;
        }
        for ((t, b), d) in trial.iter_mut().zip(&best).zip(&dir) {
            *t = b + step * d / norm;
        }
        let l = loss(&trial, scratch);
        if l < best_loss {
            best_loss = l;
            best.copy_from_slice(&trial);
        }
    }
    if !best_loss.is_finite() {
        return Err(NnError::Diverged {
            axis: name.to_string(),
            iteration: 0,
        });
    }
    Ok(best)
}
