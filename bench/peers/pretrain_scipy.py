#!/usr/bin/env python3
"""The Python peer of `dnnctl pretrain`: DNN0 per axis with numpy and scipy's BFGS.

What it does, per axis (x, y, z), to match `dnnctl pretrain --scaling mean-std
--validation-fraction 0 --jobs 1` (see docs/benchmarks.md):

- reads the dataset Parquet written by `dnnctl ingest` with polars (columns `axis`,
  `e0 e1 e2 de0 de1 de2`, `u`);
- scales the 6 inputs and the output by mean and (population) standard deviation;
- a 6-6-6-1 net like dnnctl's (`crates/dnnctl-nn/src/net.rs`): two tanh hidden layers of 6,
  a linear output;
- loss: normalized squared error on the scaled targets,
  `NSE = sum (y - t)^2 / sum (t - mean t)^2` (`crates/dnnctl-nn/src/train.rs`);
- initialization: a uniform random search, `--candidates` (default 10) parameter vectors
  drawn from U[-1, 1], the one with the lowest loss kept;
- then `scipy.optimize.minimize(method="BFGS", jac=True, options={"maxiter": N})` with the
  analytic gradient in numpy.

Prints, per axis, the seconds (scaling, initialization and BFGS; not the file read) and the
final NSE, then one JSON line with the same numbers for scripts.

    python bench/peers/pretrain_scipy.py data/dataset.parquet --maxiter 300
    OPENBLAS_NUM_THREADS=1 python bench/peers/pretrain_scipy.py data/dataset.parquet --maxiter 300
"""

import argparse
import json
import sys
import time

import numpy as np
import polars as pl
from scipy.optimize import minimize

INPUTS = ["e0", "e1", "e2", "de0", "de1", "de2"]
HIDDEN = (6, 6)


def shapes():
    sizes = [len(INPUTS), *HIDDEN, 1]
    return [(sizes[i], sizes[i + 1]) for i in range(len(sizes) - 1)]


def n_params():
    return sum(a * b + b for a, b in shapes())


def unpack(p):
    """Weights (n_in, n_out) and biases (n_out,) per layer, as views into `p`."""
    layers, off = [], 0
    for a, b in shapes():
        w = p[off : off + a * b].reshape(a, b)
        off += a * b
        c = p[off : off + b]
        off += b
        layers.append((w, c))
    return layers


def loss_and_grad(p, x, t, denom):
    """NSE and its gradient with respect to the flat parameter vector `p`."""
    (w1, b1), (w2, b2), (w3, b3) = unpack(p)
    h1 = np.tanh(x @ w1 + b1)
    h2 = np.tanh(h1 @ w2 + b2)
    y = h2 @ w3 + b3
    r = y[:, 0] - t
    loss = float(r @ r) / denom
    dy = (2.0 / denom) * r[:, None]
    g_w3 = h2.T @ dy
    g_b3 = dy.sum(axis=0)
    d2 = (dy @ w3.T) * (1.0 - h2 * h2)
    g_w2 = h1.T @ d2
    g_b2 = d2.sum(axis=0)
    d1 = (d2 @ w2.T) * (1.0 - h1 * h1)
    g_w1 = x.T @ d1
    g_b1 = d1.sum(axis=0)
    grad = np.concatenate(
        [g_w1.ravel(), g_b1, g_w2.ravel(), g_b2, g_w3.ravel(), g_b3]
    )
    return loss, grad


def loss_only(p, x, t, denom):
    (w1, b1), (w2, b2), (w3, b3) = unpack(p)
    y = np.tanh(np.tanh(x @ w1 + b1) @ w2 + b2) @ w3 + b3
    r = y[:, 0] - t
    return float(r @ r) / denom


def train_axis(x_raw, u_raw, maxiter, candidates, rng):
    started = time.perf_counter()
    mean, std = x_raw.mean(axis=0), x_raw.std(axis=0)
    std[std == 0.0] = 1.0
    x = (x_raw - mean) / std
    t = (u_raw - u_raw.mean()) / u_raw.std()
    denom = float(((t - t.mean()) ** 2).sum())
    best, best_loss = None, np.inf
    for _ in range(max(1, candidates)):
        p = rng.uniform(-1.0, 1.0, n_params())
        l = loss_only(p, x, t, denom)
        if l < best_loss:
            best, best_loss = p, l
    res = minimize(
        loss_and_grad,
        best,
        args=(x, t, denom),
        method="BFGS",
        jac=True,
        options={"maxiter": maxiter},
    )
    seconds = time.perf_counter() - started
    return {
        "seconds": seconds,
        "nse": float(res.fun),
        "initial_nse": float(best_loss),
        "iterations": int(res.nit),
        "evaluations": int(res.nfev),
        "message": str(res.message),
    }


def check_gradient(rng):
    """Finite-difference check of the analytic gradient on random data."""
    x = rng.normal(size=(50, len(INPUTS)))
    t = rng.normal(size=50)
    denom = float(((t - t.mean()) ** 2).sum())
    p = rng.uniform(-1.0, 1.0, n_params())
    _, g = loss_and_grad(p, x, t, denom)
    worst = 0.0
    for k in range(len(p)):
        h = 1e-6
        q = p.copy()
        q[k] += h
        fp = loss_only(q, x, t, denom)
        q[k] -= 2 * h
        fm = loss_only(q, x, t, denom)
        worst = max(worst, abs((fp - fm) / (2 * h) - g[k]))
    print(f"largest |finite difference - analytic gradient|: {worst:.2e}")
    return worst < 1e-6


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dataset", nargs="?", help="dataset Parquet written by dnnctl ingest")
    ap.add_argument("--maxiter", type=int, default=300, help="BFGS iterations per axis")
    ap.add_argument("--candidates", type=int, default=10, help="uniform random-search candidates")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--axes", default="x,y,z")
    ap.add_argument("--check-gradient", action="store_true", help="only check the gradient")
    a = ap.parse_args()
    rng = np.random.default_rng(a.seed)
    if a.check_gradient:
        sys.exit(0 if check_gradient(rng) else 1)
    if not a.dataset:
        ap.error("the dataset is required")
    df = pl.read_parquet(a.dataset, columns=["axis", *INPUTS, "u"])
    out = {}
    for axis in a.axes.split(","):
        d = df.filter(pl.col("axis") == axis)
        if d.height == 0:
            sys.exit(f"{a.dataset}: no rows for axis {axis}")
        x = d.select(INPUTS).to_numpy().astype(np.float64)
        u = d["u"].to_numpy().astype(np.float64)
        r = train_axis(x, u, a.maxiter, a.candidates, rng)
        out[axis] = r
        print(
            f"axis {axis}: {d.height} rows, {r['iterations']} BFGS iterations, "
            f"{r['evaluations']} evaluations, NSE {r['nse']:.3e} (after init {r['initial_nse']:.3e}), "
            f"{r['seconds']:.2f} s",
            flush=True,
        )
    print(json.dumps({"peer": "pretrain_scipy", "maxiter": a.maxiter, "axes": out}))


if __name__ == "__main__":
    main()
