//! The batch loss and gradient: the hot loop of pretraining.
//!
//! Why tight loops and not matrix products: for a 6-6-6-1 net every matrix is tiny, so a
//! matmul-per-layer formulation (faer, or numpy in the peer) streams 100,000 x 6
//! intermediates through memory five or six times per gradient, while the arithmetic is
//! only about 230 multiply-adds and 12 `tanh` per sample. Here the samples are stored
//! structure-of-arrays in blocks of [`LANES`] (the scaled inputs and target of 8 samples
//! side by side), and one block at a time goes forward and backward entirely in L1 cache:
//! every inner loop runs over the 8 lanes of a block, which the compiler turns into SIMD
//! (one AVX-512 or two AVX2 registers). The gradient is accumulated per lane and reduced
//! once at the end, so there are no horizontal sums in the loop. Memory traffic is the data
//! itself, 56 bytes per sample (6 inputs and a target, plus an 8-byte lane mask).
//!
//! The kernel is compiled three times: portable (SSE2, no FMA), AVX2+FMA and AVX-512, and
//! the best one the CPU supports is picked at run time. The FMA variants round differently
//! from the portable one (by an ulp here and there), so a model trained on a machine without
//! FMA differs in the last bits from one trained with it; on one machine the result is
//! deterministic. [`Kernel::Portable`] forces the portable code.
//!
//! The blocks are cut into [`SHARDS`] contiguous shards, each summed on its own and the
//! shard sums added in shard order, so the result depends on the shard count, which is
//! fixed, and not on how many threads run the shards ([`Scratch::with_threads`]: a rayon
//! pool of that many threads maps the shards, a thread whose core is busy taking fewer): a
//! model trained on one core and on eight is the same, byte for byte.

use crate::net::{Layout, INPUTS};
use crate::tanh::{madd, tanh_generic};
use rayon::prelude::*;
use rayon::{ThreadPool, ThreadPoolBuilder};
use std::ops::Range;
use std::sync::{Arc, Mutex};

/// Samples per block: the kernel's loops run over this many samples at a time.
pub const BLOCK: usize = 64;
/// Width of the per-parameter partial sums of the gradient.
const LANES: usize = 8;
type V = [f64; BLOCK];
type P = [f64; LANES];
/// Register tile: neurons (forward) or inputs (backward) handled together; 6, the paper's
/// layer width, measured about 12 % faster than 4 (then 2 and 1 for the rest).
const TILE: usize = 6;
const CHUNKS: usize = BLOCK / LANES;
/// Fixed number of shards a batch is summed in (see the module docs).
pub const SHARDS: usize = 8;

/// Which compiled variant of the kernel runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kernel {
    /// Baseline x86-64 / any architecture, no fused multiply-add.
    Portable,
    /// AVX2 with FMA.
    Avx2Fma,
    /// AVX-512F (with AVX2 and FMA).
    Avx512,
}

impl Kernel {
    /// The best variant this CPU runs.
    pub fn detect() -> Kernel {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                return Kernel::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                return Kernel::Avx2Fma;
            }
        }
        Kernel::Portable
    }

    /// `true` when this CPU can run the variant.
    pub fn available(self) -> bool {
        match self {
            Kernel::Portable => true,
            Kernel::Avx2Fma => matches!(Kernel::detect(), Kernel::Avx2Fma | Kernel::Avx512),
            Kernel::Avx512 => Kernel::detect() == Kernel::Avx512,
        }
    }
}

/// Scaled training rows in the kernel's blocked layout.
#[derive(Debug, Clone)]
pub struct Batch {
    rows: usize,
    /// `blocks * INPUTS` vectors: block `b`, input `i` at `b * INPUTS + i`.
    x: Vec<V>,
    t: Vec<V>,
    mask: Vec<V>,
    /// `sum (t - mean t)^2` over the rows: the NSE denominator.
    denom: f64,
}

impl Batch {
    /// Builds a batch from scaled rows `(x_s, t_s)`.
    pub fn new(rows: impl Iterator<Item = ([f64; INPUTS], f64)>) -> Batch {
        let mut x = Vec::new();
        let mut t = Vec::new();
        let mut mask = Vec::new();
        let mut n = 0usize;
        let mut targets = Vec::new();
        for (xs, ts) in rows {
            let lane = n % BLOCK;
            if lane == 0 {
                x.extend(std::iter::repeat_n([0.0; BLOCK], INPUTS));
                t.push([0.0; BLOCK]);
                mask.push([0.0; BLOCK]);
            }
            let b = n / BLOCK;
            for (i, v) in xs.iter().enumerate() {
                x[b * INPUTS + i][lane] = *v;
            }
            t[b][lane] = ts;
            mask[b][lane] = 1.0;
            targets.push(ts);
            n += 1;
        }
        let mean = if n > 0 {
            targets.iter().sum::<f64>() / n as f64
        } else {
            0.0
        };
        let denom = targets.iter().map(|v| (v - mean) * (v - mean)).sum();
        Batch {
            rows: n,
            x,
            t,
            mask,
            denom,
        }
    }

    pub fn rows(&self) -> usize {
        self.rows
    }
    /// The NSE denominator `sum (t - mean t)^2`.
    pub fn denominator(&self) -> f64 {
        self.denom
    }
    fn blocks(&self) -> usize {
        self.t.len()
    }
}

/// The kernel's working memory: activations, deltas and per-lane gradient sums of a block.
#[derive(Debug, Clone)]
struct BlockScratch {
    acts: Vec<V>,
    deltas: Vec<V>,
    gacc: Vec<P>,
    /// Each layer's weights transposed (input-major), for the backward deltas.
    wt: Vec<f64>,
    /// Zeros, the "bias" of the backward deltas.
    zeros: Vec<f64>,
}

impl BlockScratch {
    fn new(layout: &Layout) -> BlockScratch {
        BlockScratch {
            acts: padded(layout.n_hidden() + 1, [0.0; BLOCK]),
            deltas: padded(layout.n_hidden() + 1, [0.0; BLOCK]),
            gacc: padded(layout.n_params(), [0.0; LANES]),
            wt: padded(layout.n_params(), 0.0),
            zeros: padded(layout.max_width(), 0.0),
        }
    }
}

/// One shard's loss and gradient of the last call.
#[derive(Debug, Clone)]
struct ShardSum {
    loss: f64,
    grad: Vec<f64>,
}

/// A vector with unused capacity past its end, so that no cache line of it is shared with
/// the next allocation: two threads' scratch written block after block would otherwise
/// fight over the lines where their buffers meet (measured: 1.5x instead of 2x on 2 cores).
fn padded<T: Copy>(len: usize, value: T) -> Vec<T> {
    let slack = 256usize.div_ceil(std::mem::size_of::<T>().max(1));
    let mut v = Vec::with_capacity(len + slack);
    v.resize(len, value);
    v
}

/// Scratch for the kernel: a [`BlockScratch`] per thread, the shards' sums, and the threads.
#[derive(Debug)]
pub struct Scratch {
    kernel: Kernel,
    layout: Layout,
    /// One per thread of the pool (at its index in the pool), one without a pool. Each
    /// thread locks only its own, so the lock is never contended.
    blocks: Vec<Mutex<BlockScratch>>,
    shards: Vec<ShardSum>,
    /// `None`: the shards run one after another on the calling thread.
    pool: Option<Arc<ThreadPool>>,
}

impl Scratch {
    /// Scratch for `layout`, running the best kernel of this CPU on the calling thread.
    pub fn new(layout: &Layout) -> Scratch {
        Scratch::with_kernel(layout, Kernel::detect())
    }
    /// Scratch with a given kernel; falls back to [`Kernel::Portable`] when the CPU lacks it.
    pub fn with_kernel(layout: &Layout, kernel: Kernel) -> Scratch {
        let kernel = if kernel.available() {
            kernel
        } else {
            Kernel::Portable
        };
        Scratch {
            kernel,
            layout: layout.clone(),
            blocks: vec![Mutex::new(BlockScratch::new(layout))],
            shards: (0..SHARDS)
                .map(|_| ShardSum {
                    loss: 0.0,
                    grad: padded(layout.n_params(), 0.0),
                })
                .collect(),
            pool: None,
        }
    }
    /// Runs the shards on a pool of `threads` threads (1 to [`SHARDS`]; 1, or a pool the
    /// system cannot start, runs them on the calling thread). The result is the same for
    /// every thread count.
    pub fn with_threads(mut self, threads: usize) -> Scratch {
        let threads = threads.clamp(1, SHARDS);
        self.pool = (threads > 1)
            .then(|| ThreadPoolBuilder::new().num_threads(threads).build().ok())
            .flatten()
            .map(Arc::new);
        let threads = self.pool.as_ref().map_or(1, |p| p.current_num_threads());
        let layout = &self.layout;
        self.blocks.truncate(threads);
        while self.blocks.len() < threads {
            self.blocks.push(Mutex::new(BlockScratch::new(layout)));
        }
        self
    }
    pub fn kernel(&self) -> Kernel {
        self.kernel
    }
}

/// Sum of squared residuals over the batch (forward pass only). Divide by
/// [`Batch::denominator`] for NSE. `params.len()` must equal `layout.n_params()`.
pub fn sse(layout: &Layout, params: &[f64], batch: &Batch, s: &mut Scratch) -> f64 {
    assert_eq!(params.len(), layout.n_params());
    run(layout, params, batch, s, None)
}

/// Sum of squared residuals and its gradient with respect to `params` (written to `grad`).
pub fn sse_grad(
    layout: &Layout,
    params: &[f64],
    batch: &Batch,
    s: &mut Scratch,
    grad: &mut [f64],
) -> f64 {
    assert_eq!(params.len(), layout.n_params());
    assert_eq!(grad.len(), layout.n_params());
    run(layout, params, batch, s, Some(grad))
}

fn run(
    layout: &Layout,
    params: &[f64],
    batch: &Batch,
    s: &mut Scratch,
    grad: Option<&mut [f64]>,
) -> f64 {
    let want_grad = grad.is_some();
    let blocks = batch.blocks();
    let kernel = s.kernel;
    let sum_shard = |k: usize, shard: &mut ShardSum, block: &mut BlockScratch| {
        let range = k * blocks / SHARDS..(k + 1) * blocks / SHARDS;
        let g = want_grad.then_some(&mut shard.grad[..]);
        shard.loss = run_shard(kernel, layout, params, batch, range, block, g);
    };
    let Scratch {
        blocks: scratch,
        shards,
        pool,
        ..
    } = s;
    match pool {
        Some(pool) => pool.install(|| {
            shards.par_iter_mut().enumerate().for_each(|(k, shard)| {
                let thread = pool.current_thread_index().expect("a thread of the pool");
                let mut block = scratch[thread].lock().unwrap_or_else(|e| e.into_inner());
                sum_shard(k, shard, &mut block);
            })
        }),
        None => {
            let block = scratch[0].get_mut().unwrap_or_else(|e| e.into_inner());
            for (k, shard) in shards.iter_mut().enumerate() {
                sum_shard(k, shard, block);
            }
        }
    }
    if let Some(grad) = grad {
        grad.iter_mut().for_each(|g| *g = 0.0);
        for shard in shards.iter() {
            grad.iter_mut().zip(&shard.grad).for_each(|(a, b)| *a += b);
        }
    }
    shards.iter().map(|shard| shard.loss).sum()
}

/// One shard's sum of squared residuals (and gradient), on the chosen kernel.
fn run_shard(
    kernel: Kernel,
    layout: &Layout,
    params: &[f64],
    batch: &Batch,
    blocks: Range<usize>,
    w: &mut BlockScratch,
    grad: Option<&mut [f64]>,
) -> f64 {
    match kernel {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `Scratch::with_kernel` only keeps a kernel whose features the CPU has.
        Kernel::Avx512 => unsafe { run_avx512(layout, params, batch, blocks, w, grad) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above.
        Kernel::Avx2Fma => unsafe { run_avx2(layout, params, batch, blocks, w, grad) },
        _ => run_generic::<false>(layout, params, batch, blocks, w, grad),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
fn run_avx512(
    layout: &Layout,
    params: &[f64],
    batch: &Batch,
    blocks: Range<usize>,
    w: &mut BlockScratch,
    grad: Option<&mut [f64]>,
) -> f64 {
    run_generic::<true>(layout, params, batch, blocks, w, grad)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn run_avx2(
    layout: &Layout,
    params: &[f64],
    batch: &Batch,
    blocks: Range<usize>,
    w: &mut BlockScratch,
    grad: Option<&mut [f64]>,
) -> f64 {
    run_generic::<true>(layout, params, batch, blocks, w, grad)
}

#[inline(always)]
fn run_generic<const FMA: bool>(
    layout: &Layout,
    params: &[f64],
    batch: &Batch,
    blocks: Range<usize>,
    s: &mut BlockScratch,
    grad: Option<&mut [f64]>,
) -> f64 {
    let want_grad = grad.is_some();
    if want_grad {
        s.gacc.iter_mut().for_each(|g| *g = [0.0; LANES]);
    }
    let layers = layout.layers();
    let last = layers.len() - 1;
    if want_grad {
        for ll in layers {
            for j in 0..ll.n_out {
                for i in 0..ll.n_in {
                    s.wt[ll.w_off + i * ll.n_out + j] = params[ll.w_off + j * ll.n_in + i];
                }
            }
        }
    }
    let mut loss: P = [0.0; LANES];
    for b in blocks {
        let x = &batch.x[b * INPUTS..(b + 1) * INPUTS];
        // Forward: one neuron at a time over the whole block.
        for (l, ll) in layers.iter().enumerate() {
            let w = &params[ll.w_off..ll.b_off];
            let bias = &params[ll.b_off..ll.b_off + ll.n_out];
            let (before, here) = s.acts.split_at_mut(ll.act_off);
            let input: &[V] = if l == 0 {
                x
            } else {
                &before[layers[l - 1].act_off..layers[l - 1].act_off + ll.n_in]
            };
            dense_layer::<FMA>(w, ll.n_in, ll.n_out, bias, input, here, l < last);
        }
        // Residuals (masked: padding rows of the last block count zero).
        let out = layers[last].act_off;
        let r = &mut s.deltas[out];
        let (y, t, m) = (&s.acts[out], &batch.t[b], &batch.mask[b]);
        for k in 0..BLOCK {
            r[k] = (y[k] - t[k]) * m[k];
        }
        accumulate::<FMA>(r, r, &mut loss);
        if !want_grad {
            continue;
        }
        // Backward: deltas hold d(sum r^2 / 2)/d(pre-activation) per sample.
        for l in (0..=last).rev() {
            let ll = layers[l];
            let input: &[V] = if l == 0 {
                x
            } else {
                &s.acts[layers[l - 1].act_off..layers[l - 1].act_off + ll.n_in]
            };
            for j in 0..ll.n_out {
                let d = &s.deltas[ll.act_off + j];
                sum_into(d, &mut s.gacc[ll.b_off + j]);
                let gw = &mut s.gacc[ll.w_off + j * ll.n_in..ll.w_off + (j + 1) * ll.n_in];
                // TILE weights at a time: each delta chunk is loaded once for TILE sums.
                let mut i = 0;
                while i + TILE <= ll.n_in {
                    grad_tile::<TILE, FMA>(d, input, i, gw);
                    i += TILE;
                }
                while i + 2 <= ll.n_in {
                    grad_tile::<2, FMA>(d, input, i, gw);
                    i += 2;
                }
                if i < ll.n_in {
                    grad_tile::<1, FMA>(d, input, i, gw);
                }
            }
            if l > 0 {
                // Deltas of the layer's inputs: `(W^T d)_i`, the forward kernel run on the
                // transposed weights with zero bias and no activation, then `* (1 - h_i^2)`.
                let prev = layers[l - 1];
                let wt = &s.wt[ll.w_off..ll.b_off];
                let (lo, hi) = s.deltas.split_at_mut(ll.act_off);
                let dnext = &hi[..ll.n_out];
                let out = &mut lo[prev.act_off..prev.act_off + ll.n_in];
                dense_layer::<FMA>(wt, ll.n_out, ll.n_in, &s.zeros, dnext, out, false);
                let h = &s.acts[prev.act_off..prev.act_off + ll.n_in];
                for (o, h) in out.iter_mut().zip(h) {
                    for k in 0..BLOCK {
                        o[k] *= madd::<FMA>(-h[k], h[k], 1.0);
                    }
                }
            }
        }
    }
    if let Some(grad) = grad {
        for (g, acc) in grad.iter_mut().zip(&s.gacc) {
            *g = 2.0 * sum_lanes(acc);
        }
    }
    sum_lanes(&loss)
}

/// A dense layer over a block: `out[j] = act(bias[j] + sum_i w[j * n_in + i] input[i])` for
/// the `n_out` neurons, TILE at a time (each input chunk loaded once for TILE sums kept in
/// registers), the remainder two and one at a time.
#[inline(always)]
fn dense_layer<const FMA: bool>(
    w: &[f64],
    n_in: usize,
    n_out: usize,
    bias: &[f64],
    input: &[V],
    out: &mut [V],
    tanh: bool,
) {
    let mut j = 0;
    while j + TILE <= n_out {
        dense_tile::<TILE, FMA>(w, n_in, j, bias, input, out, tanh);
        j += TILE;
    }
    while j + 2 <= n_out {
        dense_tile::<2, FMA>(w, n_in, j, bias, input, out, tanh);
        j += 2;
    }
    if j < n_out {
        dense_tile::<1, FMA>(w, n_in, j, bias, input, out, tanh);
    }
}

/// Forward of neurons `j..j+T` over a block: `out = act(bias + W x)`, the `T` sums of each
/// 8-sample chunk kept in registers.
#[inline(always)]
fn dense_tile<const T: usize, const FMA: bool>(
    w: &[f64],
    n_in: usize,
    j: usize,
    bias: &[f64],
    input: &[V],
    out: &mut [V],
    tanh: bool,
) {
    for c in 0..CHUNKS {
        let mut v: [P; T] = [[0.0; LANES]; T];
        for t in 0..T {
            v[t] = [bias[j + t]; LANES];
        }
        for (i, a) in input.iter().enumerate() {
            let a = &a[c * LANES..(c + 1) * LANES];
            for t in 0..T {
                let wi = w[(j + t) * n_in + i];
                for k in 0..LANES {
                    v[t][k] = madd::<FMA>(wi, a[k], v[t][k]);
                }
            }
        }
        for t in 0..T {
            out[j + t][c * LANES..(c + 1) * LANES].copy_from_slice(&v[t]);
        }
    }
    if tanh {
        for t in 0..T {
            for x in out[j + t].iter_mut() {
                *x = tanh_generic::<FMA>(*x);
            }
        }
    }
}

/// Weight gradients `g[i..i+T] += sum over the block of d * input[i..i+T]` (per lane).
#[inline(always)]
fn grad_tile<const T: usize, const FMA: bool>(d: &V, input: &[V], i: usize, g: &mut [P]) {
    let mut v: [P; T] = [[0.0; LANES]; T];
    for c in 0..CHUNKS {
        let dc = &d[c * LANES..(c + 1) * LANES];
        for t in 0..T {
            let a = &input[i + t][c * LANES..(c + 1) * LANES];
            for k in 0..LANES {
                v[t][k] = madd::<FMA>(dc[k], a[k], v[t][k]);
            }
        }
    }
    for t in 0..T {
        for k in 0..LANES {
            g[i + t][k] += v[t][k];
        }
    }
}

/// `acc[k] += sum over c of a[c*LANES + k] * b[c*LANES + k]`: a dot product kept in
/// `LANES` partial sums (fixed order, so deterministic, and no horizontal sum per block).
#[inline(always)]
fn accumulate<const FMA: bool>(a: &V, b: &V, acc: &mut P) {
    for (ca, cb) in a.chunks_exact(LANES).zip(b.chunks_exact(LANES)) {
        for k in 0..LANES {
            acc[k] = madd::<FMA>(ca[k], cb[k], acc[k]);
        }
    }
}

/// `acc[k] += sum over c of a[c*LANES + k]`.
#[inline(always)]
fn sum_into(a: &V, acc: &mut P) {
    for ca in a.chunks_exact(LANES) {
        for k in 0..LANES {
            acc[k] += ca[k];
        }
    }
}

/// Pairwise lane sum (fixed order: deterministic).
#[inline(always)]
fn sum_lanes(v: &P) -> f64 {
    ((v[0] + v[4]) + (v[1] + v[5])) + ((v[2] + v[6]) + (v[3] + v[7]))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(n: usize) -> Vec<([f64; INPUTS], f64)> {
        (0..n)
            .map(|r| {
                let mut x = [0.0; INPUTS];
                for (i, v) in x.iter_mut().enumerate() {
                    *v = (((r * 31 + i * 17) % 101) as f64 / 50.0) - 1.0;
                }
                (x, (0.7 * x[0] - 0.4 * x[3]).tanh() + 0.1 * x[1])
            })
            .collect()
    }

    fn params(layout: &Layout) -> Vec<f64> {
        (0..layout.n_params())
            .map(|i| ((i * 7919 % 113) as f64 / 113.0 - 0.5) * 1.2)
            .collect()
    }

    /// The batch kernel equals the single-sample path summed over rows, for every variant
    /// and a row count that leaves a partial block.
    #[test]
    fn batch_matches_single_sample_sum() {
        let layout = Layout::new(&[6, 5]).unwrap();
        let p = params(&layout);
        let data = rows(37);
        let batch = Batch::new(data.iter().copied());
        let mut ws = layout.workspace();
        let mut want_g = vec![0.0; layout.n_params()];
        let mut g1 = vec![0.0; layout.n_params()];
        let mut want = 0.0;
        for (x, t) in &data {
            let r = layout.forward(&p, x, &mut ws) - t;
            want += r * r;
            layout.backward(&p, &mut ws, 2.0 * r, &mut g1);
            want_g.iter_mut().zip(&g1).for_each(|(a, b)| *a += b);
        }
        for kernel in [Kernel::Portable, Kernel::Avx2Fma, Kernel::Avx512] {
            let mut s = Scratch::with_kernel(&layout, kernel);
            let mut g = vec![0.0; layout.n_params()];
            let got = sse_grad(&layout, &p, &batch, &mut s, &mut g);
            assert!((got - want).abs() < 1e-12 * want, "{kernel:?}");
            assert!((sse(&layout, &p, &batch, &mut s) - got).abs() < 1e-12 * want);
            for (a, b) in g.iter().zip(&want_g) {
                assert!(
                    (a - b).abs() < 1e-11 * (1.0 + b.abs()),
                    "{kernel:?}: {a} vs {b}"
                );
            }
        }
    }

    /// Threads change who sums which shard, never the bits of the result; batches smaller
    /// than the shard count (empty shards) included.
    #[test]
    fn threads_do_not_change_the_bits() {
        let layout = Layout::new(&[6, 6]).unwrap();
        let p = params(&layout);
        for n in [3, 100, 5000] {
            let batch = Batch::new(rows(n).into_iter());
            let mut g1 = vec![0.0; layout.n_params()];
            let one = sse_grad(&layout, &p, &batch, &mut Scratch::new(&layout), &mut g1);
            for threads in [2, 3, 5, 8, 64] {
                let mut s = Scratch::new(&layout).with_threads(threads);
                let mut g = vec![0.0; layout.n_params()];
                let got = sse_grad(&layout, &p, &batch, &mut s, &mut g);
                assert_eq!(got.to_bits(), one.to_bits(), "{n} rows, {threads} threads");
                assert_eq!(sse(&layout, &p, &batch, &mut s).to_bits(), one.to_bits());
                for (a, b) in g.iter().zip(&g1) {
                    assert_eq!(a.to_bits(), b.to_bits(), "{n} rows, {threads} threads");
                }
            }
        }
    }

    #[test]
    fn batch_gradient_matches_finite_differences() {
        let layout = Layout::new(&[6, 6]).unwrap();
        let p = params(&layout);
        let batch = Batch::new(rows(1000).into_iter());
        let mut s = Scratch::new(&layout);
        let mut g = vec![0.0; layout.n_params()];
        sse_grad(&layout, &p, &batch, &mut s, &mut g);
        let mut pp = p.clone();
        for k in 0..layout.n_params() {
            let h = 1e-5 * (1.0 + p[k].abs());
            pp[k] = p[k] + h;
            let fp = sse(&layout, &pp, &batch, &mut s);
            pp[k] = p[k] - h;
            let fm = sse(&layout, &pp, &batch, &mut s);
            pp[k] = p[k];
            let fd = (fp - fm) / (2.0 * h);
            assert!(
                (fd - g[k]).abs() < 1e-6 * (1.0 + g[k].abs()),
                "param {k}: fd {fd} vs analytic {}",
                g[k]
            );
        }
    }

    #[test]
    fn denominator_is_total_variation() {
        let b = Batch::new([([0.0; INPUTS], 1.0), ([0.0; INPUTS], 3.0)].into_iter());
        assert_eq!(b.denominator(), 2.0);
        assert_eq!(b.rows(), 2);
    }
}
