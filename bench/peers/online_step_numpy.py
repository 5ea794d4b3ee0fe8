#!/usr/bin/env python3
"""The numpy peer of dnnctl's online control step (`cargo bench -p dnnctl-online --bench
online_step`, case `gradient_1`).

One control step of the three axes, as `crates/dnnctl-online/src/learner.rs` (its rule in
`crates/dnnctl-online/src/rules/gradient.rs`) does it with the default gradient rule
(`LearnerConfig::default()`: alpha 0.1, learning rate 3e-4, one
gradient step, leak 3e-4, weight bound 10, no normalization), per axis:

1. forward pass of the 6 scaled inputs through the 6-6-6-1 tanh net -> command `u`;
2. the fuzzy correction `du = alpha * limit * sign * phi(e / E, edot / Ed)` with
   `phi(s1, s2) = s1/2 + s2 - |s1| s2 / 2` on inputs clipped to [-1, 1]
   (`crates/dnnctl-online/src/fuzzy.rs`);
3. one gradient step of `(y_s - t_s)^2 / 2` towards the scaled `u + du`;
4. the leak towards DNN0's weights `w <- w - leak (w - w0)`, the finiteness and bound check
   (roll back when it fails), and the command clamped to the axis limit.

The nets, axis set-ups and inputs are the bench's (`crates/dnnctl-online/tests/common/mod.rs`
and `benches/online_step.rs`): PID-like 6-6 nets with weights from the same LCG, min-max
scaling fitted on the same grid, command limit 0.44, E = 1 m, Ed = 0.2 m/s, control signs
+1, -1, +1. Each step is timed on its own (`time.perf_counter_ns`); prints the median.

    python bench/peers/online_step_numpy.py              # 20,000 steps after 2,000 warm-up
    python bench/peers/online_step_numpy.py --steps 100000
"""

import argparse
import json
import time

import numpy as np

MASK = (1 << 64) - 1
A, C = 6364136223846793005, 1442695040888963407


def pid_like_params(seed, n):
    """The bench's LCG weights (`common::pid_like_net`)."""
    state = (seed * A + C) & MASK
    out = []
    for _ in range(n):
        state = (state * A + C) & MASK
        out.append(((state >> 11) / float(1 << 53) - 0.5) * 0.6)
    return out


def minmax(values):
    return float(min(values)), float(max(values))


class Axis:
    """One axis's online learner with the default gradient rule."""

    def __init__(self, seed, sign, limit=0.44, e_scale=1.0, edot_scale=0.2):
        sizes = [6, 6, 6, 1]
        n = sum(a * b + b for a, b in zip(sizes, sizes[1:]))
        flat = pid_like_params(seed, n)
        # Layers as dnnctl stores them: weights row-major by output neuron, then biases.
        self.w, self.b, off = [], [], 0
        for n_in, n_out in zip(sizes, sizes[1:]):
            self.w.append(np.array(flat[off : off + n_in * n_out]).reshape(n_out, n_in))
            off += n_in * n_out
            self.b.append(np.array(flat[off : off + n_out]))
            off += n_out
        self.w0 = [w.copy() for w in self.w]
        self.b0 = [b.copy() for b in self.b]
        rows = 2000
        lo, hi = [], []
        for c in range(6):
            col = [(((r * 31 + c * 17) % 200) / 100.0 - 1.0) * (1.0 if c < 3 else 2.0) for r in range(rows)]
            l, h = minmax(col)
            lo.append(l)
            hi.append(h)
        self.in_lo, self.in_hi = np.array(lo), np.array(hi)
        self.out_lo, self.out_hi = minmax([((r % 200) / 100.0 - 1.0) * 0.4 for r in range(rows)])
        self.sign, self.limit = sign, limit
        self.e_scale, self.edot_scale = e_scale, edot_scale
        self.alpha, self.lr, self.leak, self.bound = 0.1, 3e-4, 3e-4, 10.0
        self.events = {"nan_fallback": 0, "rollback": 0, "saturated": 0}

    def scale_input(self, x):
        return 2.0 * (x - self.in_lo) / (self.in_hi - self.in_lo) - 1.0

    def scale_output(self, u):
        return 2.0 * (u - self.out_lo) / (self.out_hi - self.out_lo) - 1.0

    def unscale_output(self, ys):
        return (ys + 1.0) * (self.out_hi - self.out_lo) / 2.0 + self.out_lo

    def step(self, x):
        xs = self.scale_input(x)
        # 1. forward
        h1 = np.tanh(self.w[0] @ xs + self.b[0])
        h2 = np.tanh(self.w[1] @ h1 + self.b[1])
        ys = float((self.w[2] @ h2 + self.b[2])[0])
        u = self.unscale_output(ys)
        if not np.isfinite(u):
            self.events["nan_fallback"] += 1
            self.w = [w.copy() for w in self.w0]
            self.b = [b.copy() for b in self.b0]
            return 0.0
        # 2. fuzzy correction
        s1 = min(max(x[0] / self.e_scale, -1.0), 1.0)
        s2 = min(max(x[3] / self.edot_scale, -1.0), 1.0)
        du = self.alpha * self.limit * self.sign * (s1 / 2.0 + s2 - abs(s1) * s2 / 2.0)
        if abs(u) >= self.limit:
            self.events["saturated"] += 1
        backup = ([w.copy() for w in self.w], [b.copy() for b in self.b])
        # 3. one gradient step towards the scaled u + du
        dy = ys - self.scale_output(u + du)
        d3 = np.array([dy])
        g_w3, g_b3 = np.outer(d3, h2), d3
        d2 = (self.w[2].T @ d3) * (1.0 - h2 * h2)
        g_w2, g_b2 = np.outer(d2, h1), d2
        d1 = (self.w[1].T @ d2) * (1.0 - h1 * h1)
        g_w1, g_b1 = np.outer(d1, xs), d1
        for k, (gw, gb) in enumerate(((g_w1, g_b1), (g_w2, g_b2), (g_w3, g_b3))):
            self.w[k] -= self.lr * gw
            self.b[k] -= self.lr * gb
        # 4. leak, check, roll back
        ok = True
        for k in range(3):
            self.w[k] -= self.leak * (self.w[k] - self.w0[k])
            self.b[k] -= self.leak * (self.b[k] - self.b0[k])
            ok = ok and bool(np.all(np.isfinite(self.w[k])) and np.all(np.abs(self.w[k] - self.w0[k]) <= self.bound))
            ok = ok and bool(np.all(np.isfinite(self.b[k])) and np.all(np.abs(self.b[k] - self.b0[k]) <= self.bound))
        if not ok:
            self.events["rollback"] += 1
            self.w, self.b = backup
        return min(max(u, -self.limit), self.limit)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--warmup", type=int, default=2000)
    a = ap.parse_args()
    axes = [Axis(1, 1.0), Axis(2, -1.0), Axis(3, 1.0)]
    inputs = [
        np.array([0.1, 0.09, 0.08, 0.2, 0.21, 0.22]),
        np.array([-0.3, -0.2, -0.1, 0.0, 0.1, 0.2]),
        np.array([0.05, 0.05, 0.05, 0.0, 0.0, 0.0]),
    ]
    for _ in range(a.warmup):
        for ax, x in zip(axes, inputs):
            ax.step(x)
    times = np.empty(a.steps)
    clock = time.perf_counter_ns
    for i in range(a.steps):
        t0 = clock()
        for ax, x in zip(axes, inputs):
            ax.step(x)
        times[i] = clock() - t0
    med = float(np.median(times)) / 1000.0
    print(f"one online control step, three axes, 1 gradient step: median {med:.1f} us over {a.steps} steps")
    print(json.dumps({"peer": "online_step_numpy", "median_us": med, "steps": a.steps}))


if __name__ == "__main__":
    main()
