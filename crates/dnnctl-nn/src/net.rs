//! The per-axis net: 6 inputs, a scaling layer, hidden tanh layers, a linear output and an
//! unscaling layer, and its single-sample forward and backward passes.
//!
//! The parameters live in one flat `Vec<f64>` (what the optimizers see). Layer `l` maps
//! `n_in` to `n_out` neurons and stores its weights row-major by output neuron
//! (`w[j * n_in + i]` from input `i` to neuron `j`), then its `n_out` biases; layers follow
//! each other from the input side. [`Layout`] holds the offsets; the batch kernel in
//! [`crate::batch`] and the single-sample path here share it.
//!
//! The single-sample path ([`Layout::forward`], [`Layout::backward`]) works in a
//! preallocated [`Workspace`] and allocates nothing: the online learner calls it every 10 ms.

use crate::error::NnError;
use crate::scaling::Scaling;
use crate::tanh::tanh;

pub use crate::inputs::{INPUTS, INPUT_NAMES};

/// One dense layer's place in the flat parameter vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LayerLayout {
    pub n_in: usize,
    pub n_out: usize,
    /// Offset of the first weight.
    pub w_off: usize,
    /// Offset of the first bias (`w_off + n_in * n_out`).
    pub b_off: usize,
    /// Offset of this layer's outputs in the workspace activations (hidden layers only).
    pub act_off: usize,
}

/// Sizes and offsets of a `6 -> hidden... -> 1` net.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Layout {
    hidden: Vec<usize>,
    layers: Vec<LayerLayout>,
    n_params: usize,
    n_hidden: usize,
}

impl Layout {
    /// A layout with the given hidden layer sizes (each at least 1, at least one layer).
    pub fn new(hidden: &[usize]) -> Result<Layout, NnError> {
        if hidden.is_empty() || hidden.contains(&0) || hidden.len() > 16 {
            return Err(NnError::InvalidConfig(format!(
                "hidden layers {hidden:?}: need 1 to 16 layers of at least one neuron"
            )));
        }
        if hidden.iter().any(|&h| h > 4096) {
            return Err(NnError::InvalidConfig(format!(
                "hidden layers {hidden:?}: at most 4096 neurons per layer"
            )));
        }
        let mut sizes = vec![INPUTS];
        sizes.extend_from_slice(hidden);
        sizes.push(1);
        let mut layers = Vec::with_capacity(sizes.len() - 1);
        let (mut off, mut act) = (0, 0);
        for w in sizes.windows(2) {
            let (n_in, n_out) = (w[0], w[1]);
            layers.push(LayerLayout {
                n_in,
                n_out,
                w_off: off,
                b_off: off + n_in * n_out,
                act_off: act,
            });
            off += n_in * n_out + n_out;
            act += n_out;
        }
        Ok(Layout {
            hidden: hidden.to_vec(),
            layers,
            n_params: off,
            n_hidden: hidden.iter().sum(),
        })
    }

    pub fn hidden(&self) -> &[usize] {
        &self.hidden
    }
    pub fn layers(&self) -> &[LayerLayout] {
        &self.layers
    }
    /// Number of parameters (weights and biases).
    pub fn n_params(&self) -> usize {
        self.n_params
    }
    /// Number of hidden neurons over all layers.
    pub fn n_hidden(&self) -> usize {
        self.n_hidden
    }
    /// Widest layer (for workspace sizing).
    pub fn max_width(&self) -> usize {
        self.hidden.iter().copied().max().unwrap_or(1).max(INPUTS)
    }

    /// A workspace for [`Layout::forward`] and [`Layout::backward`] on this layout.
    pub fn workspace(&self) -> Workspace {
        Workspace {
            x: [0.0; INPUTS],
            acts: vec![0.0; self.n_hidden + 1],
            deltas: vec![0.0; self.n_hidden + 1],
        }
    }

    /// Forward pass of one scaled input through `params`: returns the scaled output and
    /// leaves the hidden activations in `ws` for [`Layout::backward`]. No allocation.
    /// `params` must have [`Layout::n_params`] entries (checked in debug builds; callers
    /// in this crate check once up front).
    pub fn forward(&self, params: &[f64], xs: &[f64; INPUTS], ws: &mut Workspace) -> f64 {
        debug_assert_eq!(params.len(), self.n_params);
        ws.x = *xs;
        let last = self.layers.len() - 1;
        for (l, ll) in self.layers.iter().enumerate() {
            let w = &params[ll.w_off..ll.b_off];
            let b = &params[ll.b_off..ll.b_off + ll.n_out];
            for j in 0..ll.n_out {
                let row = &w[j * ll.n_in..(j + 1) * ll.n_in];
                let mut acc = b[j];
                if l == 0 {
                    for (wi, xi) in row.iter().zip(&ws.x) {
                        acc += wi * xi;
                    }
                } else {
                    let prev = self.layers[l - 1].act_off;
                    for (wi, ai) in row.iter().zip(&ws.acts[prev..prev + ll.n_in]) {
                        acc += wi * ai;
                    }
                }
                ws.acts[ll.act_off + j] = acc;
            }
            if l < last {
                // A separate pass, so the layer's tanh calls are independent straight-line
                // code the compiler interleaves (the frozen step measured 1.16 -> 0.84 us).
                for a in &mut ws.acts[ll.act_off..ll.act_off + ll.n_out] {
                    *a = tanh(*a);
                }
            }
        }
        ws.acts[self.layers[last].act_off]
    }

    /// Forward pass with a tangent: the scaled output at `xs` and its directional derivative
    /// along `dxs` (`d y_s / d x_s . dxs`, forward mode), one pass. Leaves the hidden
    /// activations in `ws` as [`Layout::forward`] does, so [`Layout::backward`] may follow;
    /// the tangents use the backward buffer, which `backward` overwrites. No allocation.
    ///
    /// Why: a net's first-order extension beyond its training range,
    /// `f(c) + f'(c) . (x - c)` with `c` the input clamped to the range, continues the slope
    /// it learnt at the edge instead of whatever its tanh units do out there.
    pub fn forward_tangent(
        &self,
        params: &[f64],
        xs: &[f64; INPUTS],
        dxs: &[f64; INPUTS],
        ws: &mut Workspace,
    ) -> (f64, f64) {
        let y = self.forward(params, xs, ws);
        let last = self.layers.len() - 1;
        for (l, ll) in self.layers.iter().enumerate() {
            let w = &params[ll.w_off..ll.b_off];
            for j in 0..ll.n_out {
                let row = &w[j * ll.n_in..(j + 1) * ll.n_in];
                let mut acc = 0.0;
                if l == 0 {
                    for (wi, ti) in row.iter().zip(dxs) {
                        acc += wi * ti;
                    }
                } else {
                    let prev = self.layers[l - 1].act_off;
                    for (wi, ti) in row.iter().zip(&ws.deltas[prev..prev + ll.n_in]) {
                        acc += wi * ti;
                    }
                }
                if l < last {
                    let a = ws.acts[ll.act_off + j];
                    acc *= 1.0 - a * a;
                }
                ws.deltas[ll.act_off + j] = acc;
            }
        }
        (y, ws.deltas[self.layers[last].act_off])
    }

    /// Backward pass after [`Layout::forward`]: writes `grad = dy * d(y_s)/d(params)`
    /// (overwriting `grad`). No allocation.
    pub fn backward(&self, params: &[f64], ws: &mut Workspace, dy: f64, grad: &mut [f64]) {
        debug_assert_eq!(grad.len(), self.n_params);
        let last = self.layers.len() - 1;
        ws.deltas[self.layers[last].act_off] = dy;
        for l in (0..=last).rev() {
            let ll = self.layers[l];
            // deltas of this layer's outputs are in ws.deltas[act_off..]; inputs:
            for j in 0..ll.n_out {
                let d = ws.deltas[ll.act_off + j];
                grad[ll.b_off + j] = d;
                let g = &mut grad[ll.w_off + j * ll.n_in..ll.w_off + (j + 1) * ll.n_in];
                if l == 0 {
                    for (gi, xi) in g.iter_mut().zip(&ws.x) {
                        *gi = d * xi;
                    }
                } else {
                    let prev = self.layers[l - 1].act_off;
                    for (gi, ai) in g.iter_mut().zip(&ws.acts[prev..prev + ll.n_in]) {
                        *gi = d * ai;
                    }
                }
            }
            if l > 0 {
                let prev = self.layers[l - 1];
                let w = &params[ll.w_off..ll.b_off];
                for i in 0..ll.n_in {
                    let mut s = 0.0;
                    for j in 0..ll.n_out {
                        s += w[j * ll.n_in + i] * ws.deltas[ll.act_off + j];
                    }
                    let h = ws.acts[prev.act_off + i];
                    ws.deltas[prev.act_off + i] = s * (1.0 - h * h);
                }
            }
        }
    }
}

/// Scratch space for the single-sample passes. Made by [`Layout::workspace`].
#[derive(Debug, Clone)]
pub struct Workspace {
    x: [f64; INPUTS],
    acts: Vec<f64>,
    deltas: Vec<f64>,
}

/// A trained per-axis net: layout, parameters and its scaling and unscaling layers.
#[derive(Debug, Clone)]
pub struct Net {
    layout: Layout,
    params: Vec<f64>,
    input_scaling: Scaling,
    output_scaling: Scaling,
    in_affine: [(f64, f64); INPUTS],
    out_affine: (f64, f64),
    out_inverse: (f64, f64),
}

impl Net {
    /// A net from its parts; checks every length and that the statistics are finite.
    pub fn new(
        layout: Layout,
        params: Vec<f64>,
        input_scaling: Scaling,
        output_scaling: Scaling,
    ) -> Result<Net, NnError> {
        if params.len() != layout.n_params() {
            return Err(NnError::ParamLength {
                expected: layout.n_params(),
                found: params.len(),
            });
        }
        if params.iter().any(|p| !p.is_finite()) {
            return Err(NnError::InvalidConfig("non-finite parameter".into()));
        }
        if input_scaling.columns() != Some(INPUTS) || !input_scaling.is_valid() {
            return Err(NnError::InvalidConfig(format!(
                "input scaling must have {INPUTS} finite columns"
            )));
        }
        if output_scaling.columns() != Some(1) || !output_scaling.is_valid() {
            return Err(NnError::InvalidConfig(
                "output scaling must have 1 finite column".into(),
            ));
        }
        let mut in_affine = [(0.0, 0.0); INPUTS];
        for (i, a) in in_affine.iter_mut().enumerate() {
            *a = input_scaling.affine(i);
        }
        let out_affine = output_scaling.affine(0);
        let out_inverse = output_scaling.inverse_affine(0);
        Ok(Net {
            layout,
            params,
            input_scaling,
            output_scaling,
            in_affine,
            out_affine,
            out_inverse,
        })
    }

    pub fn layout(&self) -> &Layout {
        &self.layout
    }
    pub fn params(&self) -> &[f64] {
        &self.params
    }
    pub fn input_scaling(&self) -> &Scaling {
        &self.input_scaling
    }
    pub fn output_scaling(&self) -> &Scaling {
        &self.output_scaling
    }

    /// A workspace for [`Net::predict`].
    pub fn workspace(&self) -> Workspace {
        self.layout.workspace()
    }

    /// Scales one raw input row.
    #[inline]
    pub fn scale_input(&self, x: &[f64; INPUTS]) -> [f64; INPUTS] {
        let mut xs = [0.0; INPUTS];
        for i in 0..INPUTS {
            xs[i] = self.in_affine[i].0 * x[i] + self.in_affine[i].1;
        }
        xs
    }
    /// Raw command to scaled output units.
    #[inline]
    pub fn scale_output(&self, u: f64) -> f64 {
        self.out_affine.0 * u + self.out_affine.1
    }
    /// Scaled output to raw command units.
    #[inline]
    pub fn unscale_output(&self, ys: f64) -> f64 {
        self.out_inverse.0 * ys + self.out_inverse.1
    }

    /// The command for one raw input row, with this net's parameters. No allocation.
    #[inline]
    pub fn predict(&self, x: &[f64; INPUTS], ws: &mut Workspace) -> f64 {
        self.predict_with(&self.params, x, ws)
    }

    /// The command for one raw input row with other parameters of the same layout (the
    /// online learner's). No allocation.
    #[inline]
    pub fn predict_with(&self, params: &[f64], x: &[f64; INPUTS], ws: &mut Workspace) -> f64 {
        let xs = self.scale_input(x);
        self.unscale_output(self.layout.forward(params, &xs, ws))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_of_paper_net() {
        let l = Layout::new(&[6, 6]).unwrap();
        assert_eq!(l.n_params(), 6 * 6 + 6 + 6 * 6 + 6 + 6 + 1);
        assert_eq!(l.layers()[2].w_off, 84);
        assert!(Layout::new(&[]).is_err());
        assert!(Layout::new(&[6, 0]).is_err());
    }

    #[test]
    fn tangent_matches_finite_differences_and_leaves_the_forward_state() {
        let layout = Layout::new(&[6, 6]).unwrap();
        let params: Vec<f64> = (0..layout.n_params())
            .map(|i| ((i * 7919 % 113) as f64 / 113.0 - 0.5) * 1.6)
            .collect();
        let xs = [0.3, -0.7, 0.9, -0.2, 0.5, -1.0];
        let dxs = [0.4, 0.0, -1.3, 0.2, 0.0, 0.7];
        let mut ws = layout.workspace();
        let (y, t) = layout.forward_tangent(&params, &xs, &dxs, &mut ws);
        assert_eq!(y, layout.forward(&params, &xs, &mut layout.workspace()));
        let h = 1e-6;
        let at = |s: f64| {
            let x: [f64; INPUTS] = std::array::from_fn(|i| xs[i] + s * dxs[i]);
            layout.forward(&params, &x, &mut layout.workspace())
        };
        let fd = (at(h) - at(-h)) / (2.0 * h);
        assert!((t - fd).abs() < 1e-7 * (1.0 + fd.abs()), "{t} vs {fd}");
        assert!(t.abs() > 1e-3, "a tangent of {t} tests nothing");
        // The backward pass after the tangent one is the backward pass after a forward one.
        let mut g1 = vec![0.0; layout.n_params()];
        let mut g2 = vec![0.0; layout.n_params()];
        layout.backward(&params, &mut ws, 1.0, &mut g1);
        let mut ws2 = layout.workspace();
        layout.forward(&params, &xs, &mut ws2);
        layout.backward(&params, &mut ws2, 1.0, &mut g2);
        assert_eq!(g1, g2);
    }

    #[test]
    fn single_sample_gradient_matches_finite_differences() {
        let l = Layout::new(&[5, 4, 3]).unwrap();
        let p: Vec<f64> = (0..l.n_params())
            .map(|i| ((i * 7919 % 97) as f64 / 97.0 - 0.5) * 1.5)
            .collect();
        let x = [0.3, -0.7, 0.1, 0.9, -0.2, 0.5];
        let mut ws = l.workspace();
        let mut g = vec![0.0; l.n_params()];
        l.forward(&p, &x, &mut ws);
        l.backward(&p, &mut ws, 1.0, &mut g);
        for k in 0..l.n_params() {
            let h = 1e-6;
            let mut pp = p.clone();
            pp[k] += h;
            let fp = l.forward(&pp, &x, &mut ws);
            pp[k] -= 2.0 * h;
            let fm = l.forward(&pp, &x, &mut ws);
            let fd = (fp - fm) / (2.0 * h);
            assert!((fd - g[k]).abs() < 1e-8, "param {k}: fd {fd} vs {}", g[k]);
        }
    }
}
