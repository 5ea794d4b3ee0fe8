#!/usr/bin/env python3
"""An independent computation of the dataset `dnnctl ingest` should produce from a PX4 ULog,
from the topics as pyulog reads them, with numpy and scipy; then the comparison of
expected_dataset.py with the Parquet file dnnctl wrote.

Usage: expected_ulog.py LOG.ulg DATASET.parquet --n N
Prints the report of expected_dataset.compare as JSON, plus "modes": command steps per
flight mode.

The definitions (what dnnctl documents for ULog): instance 0 of each topic; NED -> ENU is
(x, y, z) -> (y, x, -z); yaw = pi/2 - heading; vehicle_local_position samples with a false
*_valid flag are left out, and so are trajectory_setpoint samples with a NaN position; the
command at each vehicle_attitude_setpoint: pitch = -(ZYX pitch of q_d), roll = ZYX roll of
q_d, z = -vz of the latest vehicle_local_position_setpoint at or before it when that is at
most 4 of its median periods old (else the step is left out).
"""
import argparse
import json
import math
import os
import sys

import numpy as np
from pyulog import ULog
from scipy.spatial.transform import Rotation

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from expected_dataset import compare, median_period  # noqa: E402


def topic(u, name):
    return next(d for d in u.data_list if d.name == name and d.multi_id == 0).data


def enu(d, names):
    x, y, z = (d[n].astype(np.float64) for n in names)
    return np.stack([y, x, -z], axis=1)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("log")
    ap.add_argument("dataset")
    ap.add_argument("--n", type=int, required=True)
    ap.add_argument("--gap", type=float, default=4.0)
    a = ap.parse_args()
    u = ULog(a.log)
    lp = topic(u, "vehicle_local_position")
    keep = (lp["xy_valid"] != 0) & (lp["z_valid"] != 0)
    t = lp["timestamp"][keep] * 1e-6
    pos = enu(lp, ["x", "y", "z"])[keep]
    vel = enu(lp, ["vx", "vy", "vz"])[keep]
    yaw = (math.pi / 2 - lp["heading"].astype(np.float64))[keep] if "heading" in lp else None
    roles = {"pose": (t, pos, yaw, vel, median_period(t))}
    ts = topic(u, "trajectory_setpoint")
    rp = enu(ts, ["position[0]", "position[1]", "position[2]"])
    rv = enu(ts, ["velocity[0]", "velocity[1]", "velocity[2]"])
    keep = np.isfinite(rp).all(axis=1)
    rt = ts["timestamp"][keep] * 1e-6
    roles["ref"] = (rt, rp[keep], None, rv[keep], median_period(rt))
    att = topic(u, "vehicle_attitude_setpoint")
    q = np.stack([att[f"q_d[{i}]"].astype(np.float64) for i in (1, 2, 3, 0)], axis=1)  # x y z w
    ypr = Rotation.from_quat(q).as_euler("ZYX")
    lps = topic(u, "vehicle_local_position_setpoint")
    zt = lps["timestamp"] * 1e-6
    zp = median_period(zt)
    st = topic(u, "vehicle_status")
    names = {0: "MANUAL", 2: "POSCTL", 14: "OFFBOARD"}
    tc, cmds, modes = [], [], {}
    for i, tt in enumerate(att["timestamp"] * 1e-6):
        j = np.searchsorted(zt, tt, side="right") - 1
        if j < 0 or tt - zt[j] > a.gap * zp:
            continue
        k = np.searchsorted(st["timestamp"] * 1e-6, tt, side="right") - 1
        mode = names[int(st["nav_state"][k])] if k >= 0 else "before the first vehicle_status"
        modes[mode] = modes.get(mode, 0) + 1
        tc.append(tt)
        cmds.append((-ypr[i, 1], ypr[i, 2], -float(lps["vz"][j])))
    rep = compare(roles, np.array(tc), np.array(cmds), a.n, a.gap, 2.5, a.dataset)
    rep["modes"] = modes
    print(json.dumps(rep))


if __name__ == "__main__":
    main()
