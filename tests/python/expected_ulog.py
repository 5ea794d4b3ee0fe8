#!/usr/bin/env python3
"""An independent computation of the dataset `dnnctl ingest` should produce from a PX4 ULog,
from the topics as pyulog reads them, with numpy and scipy; then the comparison of
expected_dataset.py with the Parquet file dnnctl wrote.

Usage: expected_ulog.py LOG.ulg DATASET.parquet --n N
Prints the report of expected_dataset.compare as JSON, plus "modes": command steps per
flight mode.
       expected_ulog.py LOG.ulg --attitude
Prints the orientation of every kept pose sample as JSON ({"t_s": [...], "xyzw": [...]},
null where there is none): FLU body in ENU from vehicle_attitude's q (FRD in NED), slerped
onto the pose's timestamps with scipy, converted with rotation matrices
(R_enu_flu = P R_ned_frd D, P the NED/ENU axis swap, D = diag(1, -1, -1)), not with
dnnctl's closed form.

The definitions (what dnnctl documents for ULog): instance 0 of each topic; NED -> ENU is
(x, y, z) -> (y, x, -z); yaw = pi/2 - heading; vehicle_local_position samples with a false
*_valid flag are left out (and, without a heading but with vehicle_attitude, yaw is the
attitude's, samples without one left out), and so are trajectory_setpoint samples with a NaN position; the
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


P_ENU_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
D_FRD_FLU = np.diag([1.0, -1.0, -1.0])


def attitude_at(u, t, gap):
    """FLU-in-ENU rotations at times t (None where vehicle_attitude does not cover t)."""
    if not any(d.name == "vehicle_attitude" for d in u.data_list):
        return None
    from scipy.spatial.transform import Slerp
    va = topic(u, "vehicle_attitude")
    ta = va["timestamp"] * 1e-6
    qa = np.stack([va[f"q[{i}]"].astype(np.float64) for i in (1, 2, 3, 0)], axis=1)
    rot = Rotation.from_quat(qa)  # normalizes
    period = median_period(ta)
    out = [None] * len(t)
    inside = (t >= ta[0]) & (t <= ta[-1])
    j = np.clip(np.searchsorted(ta, t, side="right") - 1, 0, len(ta) - 1)
    exact = inside & (ta[j] == t)
    ok = inside & (exact | ((j + 1 < len(ta)) & (ta[np.minimum(j + 1, len(ta) - 1)] - ta[j] <= gap * period)))
    if ok.any():
        r = Slerp(ta, rot)(t[ok])
        m = np.einsum("ij,njk,kl->nil", P_ENU_NED, r.as_matrix(), D_FRD_FLU)
        for i, mi in zip(np.flatnonzero(ok), m):
            out[i] = Rotation.from_matrix(mi)
    return out


def breaks_of(t, keep):
    """The row rule: a run of rows left out ends the segment at the latest kept time."""
    out, last = [], None
    for ti, k in zip(t, keep):
        if k:
            last = float(ti)
        elif last is not None and (not out or out[-1] != last):
            out.append(last)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("log")
    ap.add_argument("dataset", nargs="?")
    ap.add_argument("--n", type=int)
    ap.add_argument("--gap", type=float, default=4.0)
    ap.add_argument("--attitude", action="store_true")
    a = ap.parse_args()
    u = ULog(a.log)
    lp = topic(u, "vehicle_local_position")
    keep = (lp["xy_valid"] != 0) & (lp["z_valid"] != 0)
    att = attitude_at(u, lp["timestamp"] * 1e-6, a.gap)
    if att is not None and "heading" not in lp:
        keep &= np.array([r is not None for r in att])
    if a.attitude:
        rows = [r for r, k in zip(att, keep) if k]
        print(json.dumps({
            "t_s": (lp["timestamp"][keep] * 1e-6).tolist(),
            "xyzw": [None if r is None else r.as_quat().tolist() for r in rows],
        }))
        return
    breaks = breaks_of(lp["timestamp"] * 1e-6, keep)
    t = lp["timestamp"][keep] * 1e-6
    pos = enu(lp, ["x", "y", "z"])[keep]
    vel = enu(lp, ["vx", "vy", "vz"])[keep]
    if "heading" in lp:
        yaw = (math.pi / 2 - lp["heading"].astype(np.float64))[keep]
    elif att is not None:
        yaw = np.array([r.as_euler("ZYX")[0] for r, k in zip(att, keep) if k])
    else:
        yaw = None
    roles = {"pose": (t, pos, yaw, vel, median_period(t))}
    ts = topic(u, "trajectory_setpoint")
    rp = enu(ts, ["position[0]", "position[1]", "position[2]"])
    rv = enu(ts, ["velocity[0]", "velocity[1]", "velocity[2]"])
    keep = np.isfinite(rp).all(axis=1)
    breaks += breaks_of(ts["timestamp"] * 1e-6, keep)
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
            if tc and (not breaks or breaks[-1] != tc[-1]):
                breaks.append(tc[-1])
            continue
        k = np.searchsorted(st["timestamp"] * 1e-6, tt, side="right") - 1
        mode = names[int(st["nav_state"][k])] if k >= 0 else "before the first vehicle_status"
        modes[mode] = modes.get(mode, 0) + 1
        tc.append(tt)
        cmds.append((-ypr[i, 1], ypr[i, 2], -float(lps["vz"][j])))
    rep = compare(roles, np.array(tc), np.array(cmds), a.n, a.gap, 2.5, a.dataset, breaks=breaks)
    rep["modes"] = modes
    print(json.dumps(rep))


if __name__ == "__main__":
    main()
