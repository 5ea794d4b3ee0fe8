//! The nets' six inputs per axis, `[e_k, e_k-1, e_k-2, edot_k, edot_k-1, edot_k-2]` (the error
//! in the heading frame now and at the two previous control steps, then its rate likewise),
//! built in one place: from a recorded run of steps (ingest, shadow mode) by [`at_step`], and
//! from a stream of steps (the net controllers, the DNN0-vs-PID figure) by [`InputHistory`].
//! The model file names them by [`INPUT_NAMES`], in the same order.

/// Number of net inputs.
pub const INPUTS: usize = 6;

/// Names of the six inputs, in order.
pub const INPUT_NAMES: [&str; INPUTS] = ["e0", "e1", "e2", "de0", "de1", "de2"];

/// One axis's inputs.
pub type Inputs = [f64; INPUTS];

/// One axis's inputs from its errors `[e_k, e_k-1, e_k-2]` and error rates
/// `[edot_k, edot_k-1, edot_k-2]`.
pub fn inputs(e: [f64; 3], edot: [f64; 3]) -> Inputs {
    [e[0], e[1], e[2], edot[0], edot[1], edot[2]]
}

/// The three axes' inputs at step `k` (at least 2) of a run of steps' errors and error rates.
pub fn at_step(e: &[[f64; 3]], edot: &[[f64; 3]], k: usize) -> [Inputs; 3] {
    [0, 1, 2].map(|a| {
        inputs(
            [e[k][a], e[k - 1][a], e[k - 2][a]],
            [edot[k][a], edot[k - 1][a], edot[k - 2][a]],
        )
    })
}

/// The three axes' inputs from a stream of steps: keeps `e_k-1, e_k-2, edot_k-1, edot_k-2`.
/// Before the first step the history is the first step's values (a flight starts as if it had
/// been at its first error for two steps).
#[derive(Debug, Clone, Default)]
pub struct InputHistory {
    /// Per axis `[e_k-1, e_k-2]` and `[edot_k-1, edot_k-2]`.
    history: [[f64; 4]; 3],
    started: bool,
}

impl InputHistory {
    pub fn new() -> InputHistory {
        InputHistory::default()
    }

    /// The inputs at this step, from its error and error rate per axis; then remembers them.
    pub fn push(&mut self, e: &[f64; 3], edot: &[f64; 3]) -> [Inputs; 3] {
        let mut out = [[0.0; INPUTS]; 3];
        for (axis, x) in out.iter_mut().enumerate() {
            let (e, de) = (e[axis], edot[axis]);
            let h = &mut self.history[axis];
            if !self.started {
                *h = [e, e, de, de];
            }
            *x = inputs([e, h[0], h[1]], [de, h[2], h[3]]);
            *h = [e, h[0], de, h[2]];
        }
        self.started = true;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stream_and_the_recorded_run_give_the_same_inputs() {
        let e: Vec<[f64; 3]> = (0..6)
            .map(|k| [k as f64, 10.0 + k as f64, -(k as f64)])
            .collect();
        let d: Vec<[f64; 3]> = (0..6)
            .map(|k| [0.5 * k as f64, 1.0, k as f64 * k as f64])
            .collect();
        let mut h = InputHistory::new();
        let first = h.push(&e[0], &d[0]);
        assert_eq!(first[1], [10.0, 10.0, 10.0, 1.0, 1.0, 1.0]);
        h.push(&e[1], &d[1]);
        for k in 2..6 {
            assert_eq!(h.push(&e[k], &d[k]), at_step(&e, &d, k));
        }
        assert_eq!(at_step(&e, &d, 3)[0], [3.0, 2.0, 1.0, 1.5, 1.0, 0.5]);
    }
}
