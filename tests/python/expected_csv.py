#!/usr/bin/env python3
"""An independent computation of the dataset `dnnctl ingest` should produce from a CSV export
through a mapping, with pandas and numpy; then the comparison of expected_dataset.py with the
Parquet file dnnctl wrote.

  expected_csv.py crazyflie LOG.csv DATASET.parquet --n N
  expected_csv.py ulog2csv DIR DATASET.parquet --n N

The definitions (what the mapping documents): a last line without a line end is left out; rows
failing `where` are left out; a row is left out of every role where a cell the mapping reads
from that file is empty or NaN; every row left out, and every command step without a recent
joined row, ends the segment at the latest kept time before it;
units to SI (ms -> s, deg -> rad), signs applied; NED -> ENU is (x, y, z) -> (y, x, -z) and
yaw -> pi/2 - yaw; a command column from another file is the latest row at or before the
command time when that is at most 4 of its median periods old.
"""
import argparse
import glob
import io
import json
import math
import os
import sys

import numpy as np
import pandas as pd

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from expected_dataset import compare, median_period  # noqa: E402


def read(path):
    text = open(path).read()
    if not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
    return pd.read_csv(io.StringIO(text))


def finite(d, cols):
    return np.isfinite(d[cols].to_numpy(dtype=float)).all(axis=1)


def breaks_of(t, kept, breaks):
    """Appends to `breaks` the latest kept time before each run of rows left out: every row
    left out (by `where`, a NaN, a join without a recent row) ends the segment there."""
    last = None
    for ti, k in zip(t, kept):
        if k:
            last = ti
        elif last is not None and (not breaks or breaks[-1] != last):
            breaks.append(last)


def crazyflie(path, breaks):
    d = read(path)
    pc = ["timeTick", "stateX", "stateY", "stateZ", "stateVX", "stateVY", "stateVZ", "stateYaw"]
    rc = ["timeTick", "target_x", "target_y", "target_z", "target_vx", "target_vy", "target_vz"]
    cc = ["timeTick", "ctrl_pitch", "ctrl_roll", "ctrl_vz"]
    kept = (d["target_z"] > 0.2).to_numpy() & finite(d, pc + rc + cc)
    breaks_of(d["timeTick"].to_numpy(float) * 1e-3, kept, breaks)
    d = d[kept]
    p = d
    t = p["timeTick"].to_numpy(float) * 1e-3
    roles = {"pose": (t, p[pc[1:4]].to_numpy(float), np.radians(p["stateYaw"].to_numpy(float)),
                      p[pc[4:7]].to_numpy(float), median_period(t))}
    r = d
    rt = r["timeTick"].to_numpy(float) * 1e-3
    roles["ref"] = (rt, r[rc[1:4]].to_numpy(float), None, r[rc[4:7]].to_numpy(float),
                    median_period(rt))
    c = d
    u = np.stack([-np.radians(c["ctrl_pitch"].to_numpy(float)),
                  np.radians(c["ctrl_roll"].to_numpy(float)), c["ctrl_vz"].to_numpy(float)], axis=1)
    return roles, c["timeTick"].to_numpy(float) * 1e-3, u


def enu(d, cols):
    a = d[cols].to_numpy(float)
    return np.stack([a[:, 1], a[:, 0], -a[:, 2]], axis=1)


def ulog2csv(folder, breaks, gap=4.0):
    def topic(name):
        return pd.read_csv(glob.glob(os.path.join(folder, f"*_{name}.csv"))[0])
    lp = topic("vehicle_local_position_0")
    kept = ((lp["xy_valid"] == 1) & (lp["z_valid"] == 1)).to_numpy() & finite(
        lp, ["x", "y", "z", "vx", "vy", "vz", "heading"])
    breaks_of(lp["timestamp"].to_numpy(float) * 1e-6, kept, breaks)
    lp = lp[kept]
    t = lp["timestamp"].to_numpy(float) * 1e-6
    roles = {"pose": (t, enu(lp, ["x", "y", "z"]), math.pi / 2 - lp["heading"].to_numpy(float),
                      enu(lp, ["vx", "vy", "vz"]), median_period(t))}
    ts = topic("trajectory_setpoint_0")
    pc = [f"position[{i}]" for i in range(3)]
    vc = [f"velocity[{i}]" for i in range(3)]
    kept = finite(ts, pc + vc)
    breaks_of(ts["timestamp"].to_numpy(float) * 1e-6, kept, breaks)
    ts = ts[kept]
    rt = ts["timestamp"].to_numpy(float) * 1e-6
    roles["ref"] = (rt, enu(ts, pc), None, enu(ts, vc), median_period(rt))
    att = topic("vehicle_attitude_setpoint_0")
    lps = topic("vehicle_local_position_setpoint_0")
    zt = lps["timestamp"].to_numpy(float) * 1e-6
    zp = median_period(zt)
    tc, u = [], []
    for _, row in att.iterrows():
        tt = row["timestamp"] * 1e-6
        j = np.searchsorted(zt, tt, side="right") - 1
        if j < 0 or tt - zt[j] > gap * zp:
            if tc and (not breaks or breaks[-1] != tc[-1]):
                breaks.append(tc[-1])
            continue
        tc.append(tt)
        u.append((-row["pitch_body"], row["roll_body"], -lps["vz"].iloc[j]))
    return roles, np.array(tc), np.array(u)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("kind", choices=["crazyflie", "ulog2csv"])
    ap.add_argument("log")
    ap.add_argument("dataset")
    ap.add_argument("--n", type=int, required=True)
    a = ap.parse_args()
    breaks = []
    roles, tc, u = crazyflie(a.log, breaks) if a.kind == "crazyflie" else ulog2csv(a.log, breaks)
    print(json.dumps(compare(roles, tc, u, a.n, 4.0, 2.5, a.dataset, breaks)))


if __name__ == "__main__":
    main()
