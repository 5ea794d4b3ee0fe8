#!/usr/bin/env python3
"""Flights written in the CSV layouts real logs come in, and an independent computation of the
dataset `dnnctl ingest` should make of them (pandas, numpy and scipy's Rotation; no dnnctl
code), for tests/interop/ingest_layouts.rs:

  make_layouts.py write LAYOUT OUT.csv [--from FLY.csv]
  make_layouts.py expected LAYOUT LOG.csv DATASET.parquet --n N

With --from, the flight written is a `dnnctl fly` CSV of a known vehicle (its measured pose,
reference and commands; roll, pitch and yaw from its quaternion) instead of the synthetic one,
for `dnnctl identify` on each layout (tests/interop/identify_layouts.rs).

LAYOUT:
  pandas_vectors  pandas to_csv of vector cells: `p` and `cmd` Python lists (quoted
                  "[0.33, -0.07, 2.17]"), `v` numpy arrays ("[ 0.1 -0.2  0.3]"), `sp` a 2x3
                  numpy array over two lines (position row, velocity row), `q` a list x, y, z, w
  euler_deg       roll, pitch, yaw in degrees (ZYX intrinsic), Euler setpoints roll_sp and
                  pitch_sp in degrees, written with a UTF-8 BOM and CRLF line ends
  px4_quaternion  NED world, FRD body: `q` a numpy array w, x, y, z (scalar first), the attitude
                  setpoint `q_d` a list w, x, y, z, `vz_sp` down positive

The flight (ENU): 100 Hz for 30 s, a circle of 0.8 m with the pose off the reference by a few
cm, yaw 40 + 30 sin(0.2 t) deg, the measured roll and pitch a few degrees, commands a
PD-like law of the heading-frame error (pitch towards +x positive, roll towards -y positive,
dnnctl's signs). `expected` also prints the measured orientation (x, y, z, w) of the first
rows as scipy computes it (for the NED layout, the ENU/FLU orientation it was written from).
"""
import argparse
import ast
import io
import json
import math
import os
import re
import sys

import numpy as np
import pandas as pd
from scipy.spatial.transform import Rotation

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from expected_dataset import compare, median_period  # noqa: E402

RATE_HZ = 100
SECONDS = 30.0


def flight():
    """Per row: t, position, velocity, reference position and velocity, roll, pitch, yaw (rad,
    ENU/FLU ZYX), commanded pitch, roll (rad), vz (m/s)."""
    rows = []
    for k in range(int(SECONDS * RATE_HZ)):
        t = k / RATE_HZ
        ref = np.array([0.8 * math.cos(0.4 * t), 0.8 * math.sin(0.4 * t), 1.0 + 0.1 * math.sin(0.5 * t)])
        vref = np.array([-0.32 * math.sin(0.4 * t), 0.32 * math.cos(0.4 * t), 0.05 * math.cos(0.5 * t)])
        p = ref + np.array([-0.05 * math.sin(0.9 * t), 0.04 * math.cos(0.7 * t), -0.03])
        v = vref + np.array([-0.045 * math.cos(0.9 * t), -0.028 * math.sin(0.7 * t), 0.0])
        yaw = math.radians(40.0 + 30.0 * math.sin(0.2 * t))
        roll, pitch = math.radians(5.0 * math.sin(0.7 * t)), math.radians(4.0 * math.cos(0.5 * t))
        c, s = math.cos(yaw), math.sin(yaw)
        e = ref - p
        ex, ey = c * e[0] + s * e[1], -s * e[0] + c * e[1]
        u = (0.4 * ex + 0.01 * math.sin(1.1 * t), -0.4 * ey, 0.9 * e[2] + vref[2])
        rows.append((t, p, v, ref, vref, (roll, pitch, yaw), u))
    return rows


def flown(path):
    """The rows of `flight` from a `dnnctl fly` CSV (read by pandas, no dnnctl code)."""
    d = pd.read_csv(path)
    col = lambda *names: d[list(names)].to_numpy(float)  # noqa: E731
    p, v = col("x_m", "y_m", "z_m"), col("vx_m_s", "vy_m_s", "vz_m_s")
    ref, vref = col("ref_x_m", "ref_y_m", "ref_z_m"), col("ref_vx_m_s", "ref_vy_m_s", "ref_vz_m_s")
    ypr = Rotation.from_quat(col("qx", "qy", "qz", "qw")).as_euler("ZYX")
    u = col("cmd_pitch_rad", "cmd_roll_rad", "cmd_vz_m_s")
    t = d["t_s"].to_numpy(float)
    return [(t[k], p[k], v[k], ref[k], vref[k], tuple(ypr[k][::-1]), tuple(u[k])) for k in range(len(t))]


def floats(v):
    """A Python list of floats: pandas writes it as `[0.33, -0.07, 2.17]`."""
    return [float(x) for x in v]


def write(layout, out, rows):
    if layout == "pandas_vectors":
        d = pd.DataFrame({
            "time": [r[0] for r in rows],
            "p": [floats(r[1]) for r in rows],
            "v": [np.array(r[2]) for r in rows],
            "sp": [np.array([r[3], r[4]]) for r in rows],
            "q": [floats(Rotation.from_euler("ZYX", r[5][::-1]).as_quat()) for r in rows],
            "cmd": [floats(r[6]) for r in rows],
        })
        d.to_csv(out, index=False)
    elif layout == "euler_deg":
        d = pd.DataFrame({"t": [r[0] for r in rows]})
        for i, a in enumerate("xyz"):
            d[a] = [r[1][i] for r in rows]
            d["v" + a] = [r[2][i] for r in rows]
            d["ref_" + a] = [r[3][i] for r in rows]
            d["ref_v" + a] = [r[4][i] for r in rows]
        for i, a in enumerate(["roll", "pitch", "yaw"]):
            d[a] = [math.degrees(r[5][i]) for r in rows]
        d["pitch_sp"] = [math.degrees(r[6][0]) for r in rows]
        d["roll_sp"] = [math.degrees(r[6][1]) for r in rows]
        d["vz_sp"] = [r[6][2] for r in rows]
        d.to_csv(out, index=False, encoding="utf-8-sig", lineterminator="\r\n")
    else:
        ned = lambda v: np.array([v[1], v[0], -v[2]])  # noqa: E731
        meas, sp = [], []
        for r in rows:
            roll, pitch, yaw = r[5]
            # ENU/FLU ZYX (roll, pitch, yaw) is NED/FRD ZYX (roll, -pitch, pi/2 - yaw).
            meas.append(Rotation.from_euler("ZYX", [math.pi / 2 - yaw, -pitch, roll]))
            sp.append(Rotation.from_euler("ZYX", [math.pi / 2 - yaw, -r[6][0], r[6][1]]))
        d = pd.DataFrame({
            "timestamp": [int(round(r[0] * 1e6)) + 1_000_000 for r in rows],
            "x": [ned(r[1])[0] for r in rows], "y": [ned(r[1])[1] for r in rows],
            "z": [ned(r[1])[2] for r in rows],
            "vel": [ned(r[2]) for r in rows],
            "q": [m.as_quat(scalar_first=True) for m in meas],
            "pos_sp": [floats(ned(r[3])) for r in rows],
            "vel_sp": [floats(ned(r[4])) for r in rows],
            "q_d": [floats(s.as_quat(scalar_first=True)) for s in sp],
            "vz_sp": [-r[6][2] for r in rows],
        })
        d.to_csv(out, index=False)


def cell(s):
    """A vector cell as pandas wrote it: a Python list (JSON) or a numpy array's str."""
    s = s.strip()
    if "," in s:
        return np.array(json.loads(s), float)
    s = re.sub(r"\[\s+", "[", s)
    s = re.sub(r"\s+\]", "]", s)
    return np.array(ast.literal_eval(re.sub(r"\s+", ",", s)), float)


def cells(d, col):
    return np.stack([cell(s) for s in d[col]])


def enu(a):
    return np.stack([a[:, 1], a[:, 0], -a[:, 2]], axis=1)


def expected(layout, log):
    """roles, command times, commands, the measured orientation (x, y, z, w) or None."""
    d = pd.read_csv(log, encoding="utf-8-sig")
    if layout == "pandas_vectors":
        t = d["time"].to_numpy(float)
        q = cells(d, "q")
        pos, vel, sp, u = cells(d, "p"), cells(d, "v"), cells(d, "sp"), cells(d, "cmd")
        ref, vref = sp[:, 0, :], sp[:, 1, :]
        yaw = Rotation.from_quat(q).as_euler("ZYX")[:, 0]
    elif layout == "euler_deg":
        t = d["t"].to_numpy(float)
        pos, vel = d[["x", "y", "z"]].to_numpy(float), d[["vx", "vy", "vz"]].to_numpy(float)
        ref = d[["ref_x", "ref_y", "ref_z"]].to_numpy(float)
        vref = d[["ref_vx", "ref_vy", "ref_vz"]].to_numpy(float)
        r = Rotation.from_euler("ZYX", d[["yaw", "pitch", "roll"]].to_numpy(float), degrees=True)
        q, yaw = r.as_quat(), r.as_euler("ZYX")[:, 0]
        u = np.stack([np.radians(d["pitch_sp"].to_numpy(float)),
                      np.radians(d["roll_sp"].to_numpy(float)), d["vz_sp"].to_numpy(float)], axis=1)
    else:
        t = d["timestamp"].to_numpy(float) * 1e-6
        pos, vel = enu(d[["x", "y", "z"]].to_numpy(float)), enu(cells(d, "vel"))
        ref, vref = enu(cells(d, "pos_sp")), enu(cells(d, "vel_sp"))
        yaw = math.pi / 2 - Rotation.from_quat(cells(d, "q"), scalar_first=True).as_euler("ZYX")[:, 0]
        e = Rotation.from_quat(cells(d, "q_d"), scalar_first=True).as_euler("ZYX")
        u = np.stack([-e[:, 1], e[:, 2], -d["vz_sp"].to_numpy(float)], axis=1)
        # The ENU/FLU orientation the NED/FRD one was written from (the flight's own).
        q = np.stack([Rotation.from_euler("ZYX", r[5][::-1]).as_quat() for r in flight()])
    per = median_period(t)
    roles = {"pose": (t, pos, yaw, vel, per), "ref": (t, ref, None, vref, per)}
    return roles, t, u, q


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("what", choices=["write", "expected"])
    ap.add_argument("layout", choices=["pandas_vectors", "euler_deg", "px4_quaternion"])
    ap.add_argument("log")
    ap.add_argument("dataset", nargs="?")
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--from", dest="fly", help="a `dnnctl fly` CSV to write instead of the synthetic flight")
    a = ap.parse_args()
    if a.what == "write":
        write(a.layout, a.log, flight() if a.fly is None else flown(a.fly))
        return
    roles, tc, u, q = expected(a.layout, a.log)
    report = compare(roles, tc, u, a.n, 4.0, 2.5, a.dataset, [])
    report["orientation_xyzw"] = None if q is None else q[:50].tolist()
    print(json.dumps(report))


if __name__ == "__main__":
    main()
