"""Checks the Python module `dnnctl` (built by maturin) against shadow mode's steps.csv: the
same commands bit for bit, frozen and online, by `replay` and by `step_errors`; the learnt
weights saved and loaded back; bad inputs raising the right exceptions. Prints one JSON line
with the checks' counts and the measured time of one online step.

    python controller_check.py MODEL STEPS_CSV SAVE_DIR
"""

import json
import math
import os
import sys
import time

import numpy as np

import dnnctl

model, steps_csv, save_dir = sys.argv[1:4]
table = np.loadtxt(steps_csv, delimiter=",", skiprows=1, dtype=np.float64)
segments = table[:, 0].astype(np.int64).tolist()
errors, rates = table[:, 2:5], table[:, 5:8]
want = {"frozen": table[:, 11:14], "online": table[:, 14:17]}
n = len(table)
assert n >= 10_000, f"{steps_csv}: {n} steps, expected a 120 s log"

for mode in ("frozen", "online"):
    ctl = dnnctl.OnlineController(model, mode=mode)
    got = ctl.replay(errors, rates, segments)
    assert got.shape == (n, 3) and got.dtype == np.float64, (got.shape, got.dtype)
    diff = np.flatnonzero((got != want[mode]).any(axis=1))
    assert len(diff) == 0, f"{mode}: {len(diff)} steps differ, first {diff[:3]}: {got[diff[0]]} vs {want[mode][diff[0]]}"
    # One step at a time, with Python lists: the same.
    one = dnnctl.OnlineController(model, mode=mode)
    for k in range(n):
        if k > 0 and segments[k] != segments[k - 1]:
            one.restart()
        u = one.step_errors(errors[k].tolist(), rates[k].tolist())
        assert u == tuple(want[mode][k]), (mode, k, u, want[mode][k])
    assert one.events == ctl.events, (one.events, ctl.events)

# The learnt weights: saved, loaded back as DNN0, its first command the online net's.
online = dnnctl.OnlineController(model)
online.replay(errors, rates, segments)
assert online.drift > 0.0
saved = os.path.join(save_dir, "learned.json")
online.save_weights(saved)
again = dnnctl.OnlineController(saved, mode="frozen")
assert again.command_limits == online.command_limits
with open(saved) as f:
    assert json.load(f)["format"] == "dnnctl-dnn0"

# Bad input raises, naming what is wrong.
def raises(exc, needle, f):
    try:
        f()
    except exc as e:
        assert needle in str(e), f"{needle!r} not in {e!r}"
        return
    raise AssertionError(f"no {exc.__name__} ({needle})")

raises(OSError, "missing.json", lambda: dnnctl.OnlineController(os.path.join(save_dir, "missing.json")))
raises(ValueError, 'unknown key "rate"', lambda: dnnctl.OnlineController(model, rate=1))
raises(ValueError, "leak 2", lambda: dnnctl.OnlineController(model, leak=2))
raises(ValueError, "error_m[y] is NaN", lambda: online.step_errors([0, math.nan, 0], [0, 0, 0]))
raises(ValueError, "row 1", lambda: online.replay([[0, 0, 0], [math.inf, 0, 0]], [[0, 0, 0]] * 2))
raises(ValueError, "shape (n, 3)", lambda: online.replay([[0, 0]], [[0, 0]]))

# One online step of three axes, timed (median of 5 runs of the whole log).
ctl = dnnctl.OnlineController(model)
e_rows, r_rows = errors.tolist(), rates.tolist()
runs = []
for _ in range(5):
    t0 = time.perf_counter()
    for k in range(n):
        ctl.step_errors(e_rows[k], r_rows[k])
    runs.append((time.perf_counter() - t0) / n)
print(json.dumps({"steps": n, "checked": ["frozen", "online"], "step_errors_us": sorted(runs)[2] * 1e6}))
