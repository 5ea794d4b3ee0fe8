"""Checks the Python module `dnnctl` (built by maturin) on a thrust-commanded vehicle at 50 Hz
(the PX4 x500 file at control_rate_hz 50, its z command a thrust in N). Told the vehicle's
rate and z command (control_rate_hz=50, z_command="thrust"), it commands what shadow mode did
on a 50 Hz thrust log (steps.csv, which the C ABI equals bit for bit: tests/thrust_50hz.rs),
bit for bit, frozen and online, by `replay` and by `step_errors`, the z command a thrust about
the hover's; and by `step` what evaluate's controller commanded on closed-loop 50 Hz flights
of the x500. A wrong rate, a vertical-velocity model on this thrust vehicle and this thrust
model on a vertical-velocity vehicle raise ValueError naming what differs. Prints one JSON
line with the counts.

    python controller_thrust_check.py MODEL STEPS_CSV FROZEN_CSV ONLINE_CSV VV_MODEL HOVER_N

Each flight CSV row: position (3), velocity (3), yaw, reference position (3), reference
velocity (3), reference velocity ahead (3), reference acceleration ahead (3), command (3).
"""

import json
import sys

import numpy as np

import dnnctl

model, steps_csv, frozen_csv, online_csv, vv_model = sys.argv[1:6]
hover_n = float(sys.argv[6])
vehicle = {"control_rate_hz": 50, "z_command": "thrust"}

with open(steps_csv) as f:
    header = f.readline().strip().split(",")
table = np.loadtxt(steps_csv, delimiter=",", skiprows=1, dtype=np.float64)


def columns(first):
    c = header.index(first)
    return table[:, c : c + 3]


segments = table[:, 0].astype(np.int64).tolist()
errors, rates = columns("e_x_m"), columns("edot_x_m_s")
want = {"frozen": columns("u_dnn0_x"), "online": columns("u_online_x")}
n = len(table)
# 60 s at 50 Hz.
assert 2800 <= n <= 3100, f"{steps_csv}: {n} steps, expected a 60 s log at 50 Hz"

for mode in ("frozen", "online"):
    z = want[mode][:, 2]
    assert abs(z.mean() - hover_n) < 0.1 * hover_n, f"{mode}: mean z command {z.mean()} N"
    ctl = dnnctl.OnlineController(model, mode=mode, **vehicle)
    got = ctl.replay(errors, rates, segments)
    diff = np.flatnonzero((got != want[mode]).any(axis=1))
    assert len(diff) == 0, f"{mode}: {len(diff)} steps differ, first {diff[:3]}: {got[diff[0]]} vs {want[mode][diff[0]]}"
    one = dnnctl.OnlineController(model, mode=mode, **vehicle)
    for k in range(n):
        if k > 0 and segments[k] != segments[k - 1]:
            one.restart()
        u = one.step_errors(errors[k].tolist(), rates[k].tolist())
        assert u == tuple(want[mode][k]), (mode, k, u, want[mode][k])
    # The check can fail: 1 mm more error at step 1000 changes that step's command.
    bumped = errors.copy()
    bumped[1000, 0] += 1e-3
    moved = dnnctl.OnlineController(model, mode=mode, **vehicle).replay(bumped, rates, segments)
    first = np.flatnonzero((moved != want[mode]).any(axis=1))
    assert len(first) > 0 and first[0] == 1000, (mode, first[:3])

# Closed loop: evaluate's controller on the x500 at 50 Hz, stepped from states.
flown = 0
for mode, path in (("frozen", frozen_csv), ("online", online_csv)):
    rows = np.loadtxt(path, delimiter=",", skiprows=1, dtype=np.float64)
    assert len(rows) >= 600, f"{path}: {len(rows)} steps, expected 14 s at 50 Hz"
    ctl = dnnctl.OnlineController(model, mode=mode, **vehicle)
    for k, row in enumerate(rows):
        r = row.tolist()
        u = ctl.step(r[0:3], r[3:6], r[6], r[7:10], r[10:13])
        assert u == tuple(r[19:22]), (mode, k, u, r[19:22])
    assert abs(rows[:, 21].mean() - hover_n) < 0.1 * hover_n, rows[:, 21].mean()
    flown += len(rows)


def raises(needles, f):
    try:
        f()
    except ValueError as e:
        for needle in needles:
            assert needle in str(e), f"{needle!r} not in {e!r}"
        return str(e)
    raise AssertionError(f"no ValueError ({needles})")


refusals = [
    raises(["50 Hz", "100 Hz"], lambda: dnnctl.OnlineController(model, control_rate_hz=100, z_command="thrust")),
    raises(
        ['z_command "thrust"', "commands a vertical velocity in m/s", "its z_command"],
        lambda: dnnctl.OnlineController(vv_model, z_command="thrust"),
    ),
    raises(
        ['z_command "vertical_velocity"', "commands a collective thrust in N", "its z_command"],
        lambda: dnnctl.OnlineController(model, control_rate_hz=50, z_command="vertical_velocity"),
    ),
    raises(["z_command"], lambda: dnnctl.OnlineController(model, z_command="newtons")),
]
# Declared as they are, both models are taken.
dnnctl.OnlineController(vv_model, z_command="vertical_velocity", control_rate_hz=100)
print(json.dumps({"steps": n, "closed_loop_steps": flown, "refusals": refusals}))
