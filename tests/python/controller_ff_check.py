"""Checks the Python module `dnnctl` (built by maturin) with the learner beyond the paper
(learner="ff"): `step_ahead` on a closed-loop flight of `evaluate --learner ff`'s controller
commands the same numbers bit for bit, frozen and online; the learnt feed-forward weights and
bias saved and loaded back; bad settings and bad reference inputs raising ValueError, naming
them. Prints one JSON line with the counts and the time of one step (row conversion included).

    python controller_ff_check.py MODEL FROZEN_CSV ONLINE_CSV SAVE_DIR

Each CSV row: position (3), velocity (3), yaw, reference position (3), reference velocity
(3), reference velocity ahead (3), reference acceleration ahead (3), command (3).
"""

import json
import math
import os
import sys
import time

import numpy as np

import dnnctl

model, frozen_csv, online_csv, save_dir = sys.argv[1:5]


def fly(ctl, table):
    """Steps `ctl` through the rows; returns the steps whose command differs."""
    bad = []
    for k, row in enumerate(table):
        r = row.tolist()
        u = ctl.step_ahead(r[0:3], r[3:6], r[6], r[7:10], r[10:13], r[13:16], r[16:19])
        if u != tuple(r[19:22]):
            bad.append((k, u, r[19:22]))
    return bad


steps, per_step_us = 0, {}
for mode, path in (("frozen", frozen_csv), ("online", online_csv)):
    table = np.loadtxt(path, delimiter=",", skiprows=1, dtype=np.float64)
    assert len(table) > 1000, f"{path}: {len(table)} steps"
    ctl = dnnctl.OnlineController(model, learner="ff", mode=mode)
    assert ctl.preview_s == 0.15, ctl.preview_s
    assert ctl.acceleration_window_s == 0.6, ctl.acceleration_window_s
    t0 = time.perf_counter()
    bad = fly(ctl, table)
    per_step_us[mode] = (time.perf_counter() - t0) / len(table) * 1e6
    assert not bad, f"{mode}: {len(bad)} steps differ, first {bad[0]}"
    steps += len(table)
    if mode == "online":
        saved = os.path.join(save_dir, "learned_ff.json")
        ctl.save_weights(saved)
        with open(saved) as f:
            axes = json.load(f)["axes"]
        w = [a["learned"]["feedforward_weights"] for a in axes]
        assert abs(w[0][0]) > 1e-3 and abs(w[1][0]) > 1e-3, w
        assert "bias" in axes[2]["learned"], axes[2]["learned"]
        again = dnnctl.OnlineController(saved, learner="ff")
        again.save_weights(os.path.join(save_dir, "again_ff.json"))
        with open(os.path.join(save_dir, "again_ff.json")) as f:
            assert [a["learned"] for a in json.load(f)["axes"]] == [a["learned"] for a in axes]


def raises(needle, f):
    try:
        f()
    except ValueError as e:
        assert needle in str(e), f"{needle!r} not in {e!r}"
        return
    raise AssertionError(f"no ValueError ({needle})")


ff = dnnctl.OnlineController(model, learner="ff")
z = [0.0, 0.0, 0.0]
raises("call step_ahead", lambda: ff.step(z, z, 0.0, z, z))
raises("call step_errors_ahead", lambda: ff.step_errors(z, z))
raises("ahead_acceleration_m_s2[z] is NaN", lambda: ff.step_ahead(z, z, 0.0, z, z, z, [0, 0, math.nan]))
raises("ahead_velocity_m_s[x] is inf", lambda: ff.step_errors_ahead(z, z, [math.inf, 0, 0], z))
raises("feedforward.preview_s 5 is out of range", lambda: dnnctl.OnlineController(model, learner="ff", feedforward={"preview_s": 5}))
raises('give "learner": "ff"', lambda: dnnctl.OnlineController(model, feedforward={"leak": 0.1}))
raises("unknown field `gain`", lambda: dnnctl.OnlineController(model, learner="ff", feedforward={"gain": 1}))
assert dnnctl.OnlineController(model).preview_s == 0.0
assert dnnctl.OnlineController(model).acceleration_window_s == 0.0
raises("feedforward.acceleration_window_s 0 is out of range", lambda: dnnctl.OnlineController(model, learner="ff", feedforward={"acceleration_window_s": 0}))
# The time of one step_ahead with the CSV row's conversion to lists (not asserted).
print(json.dumps({"ff_steps": steps, "checked": ["frozen", "online"], "step_ahead_us": per_step_us}))
