#!/usr/bin/env python3
"""Rewrites a simulated flight (a `dnnctl fly` CSV of a known vehicle) as third-party tools
would log it, for `dnnctl identify` on real-log formats (tests/identify.rs):

  fly_to_px4.py ulog FLY.csv OUT.ulg [--thrust HOVER_THROTTLE HOVER_N | --tracking]
                                           a PX4 ULog written with pyulog's ULog.write_ulog
                                           (--tracking: without the setpoint topics and
                                           vehicle_status, a tracking log)
  fly_to_px4.py crazyflie FLY.csv OUT.csv  a cflib / crazyflie-suite style CSV

Both from the fly CSV's measured columns (the estimate the controller saw, its commands and
the reference), not from dnnctl's readers.

ULog (PX4 v1.14 message layouts, NED world, FRD body; times in us from 5 s after boot):
vehicle_local_position (x, y, z, vx, vy, vz, heading) at every row; vehicle_attitude (q,
w-x-y-z, FRD in NED) at twice the rate (the rows, and slerped half-way between them, as PX4
logs the attitude faster than the position); vehicle_attitude_setpoint (q_d from the
commanded roll, pitch (nose up positive in FRD: minus dnnctl's) and the heading);
vehicle_local_position_setpoint (vz = minus the vertical-velocity command, the position
loop's output) and trajectory_setpoint (position and velocity of the reference) at every row;
vehicle_status OFFBOARD at 2 Hz. With --thrust (a thrust-commanded vehicle's flight, whose
command column is the collective thrust in N) the attitude setpoint's thrust_body[2] is that
thrust normalised as PX4 logs it, -thrust * HOVER_THROTTLE / HOVER_N (up negative in NED),
and the position setpoint's vz is 0 (else thrust_body[2] is -0.5).

Crazyflie CSV: timeTick in ms (integers, from 12345 ms), stateX/Y/Z and stateVX/VY/VZ (m,
m/s, ENU-like: x forward, y left, z up, as the Crazyflie's frame), stateQX/QY/QZ/QW (the
Kalman estimator's quaternion, x-y-z-w), target_x/y/z and target_vx/vy/vz, ctrl_pitch and
ctrl_roll in degrees (ctrl_pitch positive nose up, the opposite of dnnctl's pitch command),
ctrl_vz (m/s); the first second on the ground (targets all zero) before the flight.
"""
import csv
import math
import struct
import sys

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

# The uORB formats (PX4 v1.14's msg/ files) are the ones make_ulog.py writes, plus the attitude.
from make_ulog import ATTITUDE_FORMAT, FORMATS as SETPOINT_FORMATS, T0_US  # noqa: E402

P_NED_ENU = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
D_FRD_FLU = np.diag([1.0, -1.0, -1.0])
FORMATS = {**SETPOINT_FORMATS, "vehicle_attitude": ATTITUDE_FORMAT}


def read_fly(path):
    with open(path) as f:
        r = csv.reader(f)
        head = next(r)
        rows = np.array([[float(x) for x in row] for row in r])
    return {h: rows[:, i] for i, h in enumerate(head)}


def ned(v):
    return np.stack([v[1], v[0], -v[2]], axis=1)


def wxyz(rot):
    q = rot.as_quat()  # x y z w
    return q[:, [3, 0, 1, 2]]


def ned_frd(rot_enu_flu):
    """FRD in NED of FLU-in-ENU rotations, by matrices: R_ned_frd = P R_enu_flu D."""
    m = np.einsum("ij,njk,kl->nil", P_NED_ENU, rot_enu_flu.as_matrix(), D_FRD_FLU)
    return Rotation.from_matrix(m)


# A tracking log's ULog: the pose, its attitude and the reference only (no command topics).
TRACKING_TOPICS = ("vehicle_local_position", "vehicle_attitude", "trajectory_setpoint")


def write_ulog(d, out, thrust=None, tracking=False):
    from pyulog import ULog
    t = d["t_s"]
    ts = T0_US + np.round(t * 1e6).astype(np.int64)
    pos = ned([d["x_m"], d["y_m"], d["z_m"]])
    vel = ned([d["vx_m_s"], d["vy_m_s"], d["vz_m_s"]])
    att = Rotation.from_quat(np.stack([d["qx"], d["qy"], d["qz"], d["qw"]], axis=1))
    att_ned = ned_frd(att)
    heading = att_ned.as_euler("ZYX")[:, 0]
    # The attitude at twice the pose rate.
    mid = 0.5 * (t[1:] + t[:-1])
    ta = np.sort(np.concatenate([t, mid]))
    qa = wxyz(Slerp(t, att_ned)(ta))
    tsa = T0_US + np.round(ta * 1e6).astype(np.int64)
    # The commanded attitude: roll, FRD pitch (nose up) = -dnnctl's pitch, the heading.
    q_d = np.array([
        [math.cos(r / 2) * math.cos(p / 2) * math.cos(y / 2) + math.sin(r / 2) * math.sin(p / 2) * math.sin(y / 2),
         math.sin(r / 2) * math.cos(p / 2) * math.cos(y / 2) - math.cos(r / 2) * math.sin(p / 2) * math.sin(y / 2),
         math.cos(r / 2) * math.sin(p / 2) * math.cos(y / 2) + math.sin(r / 2) * math.cos(p / 2) * math.sin(y / 2),
         math.cos(r / 2) * math.cos(p / 2) * math.sin(y / 2) - math.sin(r / 2) * math.sin(p / 2) * math.cos(y / 2)]
        for r, p, y in zip(d["cmd_roll_rad"], -d["cmd_pitch_rad"], heading)])
    rp = ned([d["ref_x_m"], d["ref_y_m"], d["ref_z_m"]])
    rv = ned([d["ref_vx_m_s"], d["ref_vy_m_s"], d["ref_vz_m_s"]])
    n = len(t)
    z3 = np.zeros(n)
    if thrust is None:
        tb, vz_sp = np.full(n, -0.5), -d["cmd_vz_m_s"]
    else:
        tb, vz_sp = -d["cmd_vz_m_s"] * thrust[0] / thrust[1], z3
    rows = {
        "vehicle_local_position": [
            (ts[i], ts[i] - 500, True, True, True, True, *pos[i], *vel[i], heading[i])
            for i in range(n)],
        "vehicle_attitude": [(tsa[i], tsa[i] - 500, *qa[i], 0.0, 0.0, 0.0, 0.0, 0)
                             for i in range(len(ta))],
        "vehicle_attitude_setpoint": [
            (ts[i], d["cmd_roll_rad"][i], -d["cmd_pitch_rad"][i], heading[i], 0.0, *q_d[i],
             0.0, 0.0, tb[i], False, False) for i in range(n)],
        "vehicle_local_position_setpoint": [
            (ts[i], *rp[i], 0.0, 0.0, vz_sp[i], 0.0, 0.0, 0.0, 0.0, 0.0, -0.5,
             heading[i], 0.0) for i in range(n)],
        "trajectory_setpoint": [
            (ts[i], *rp[i], *rv[i], z3[i], z3[i], z3[i], 0.0, 0.0, 0.0, heading[i], 0.0)
            for i in range(n)],
        "vehicle_status": [(ts[i] + 10, T0_US, 14, 2) for i in range(0, n, 50)],
    }
    if tracking:
        rows = {k: v for k, v in rows.items() if k in TRACKING_TOPICS}
    u = ULog(None)
    u._file_version = 1
    u._start_timestamp = T0_US - 1000
    u._msg_info_dict = {"sys_name": "PX4", "ver_hw": "SITL"}
    u._msg_info_dict_types = {"sys_name": "char[3]", "ver_hw": "char[4]"}
    for name, f in FORMATS.items():
        u._message_formats[name] = ULog.MessageFormat((name + ":" + f).encode(), None)
    for msg_id, (name, vals) in enumerate(sorted(rows.items())):
        body = struct.pack("<BH", 0, msg_id) + name.encode()
        sub = ULog._MessageAddLogged(body, None, u._message_formats)
        arr = np.array([tuple(v) for v in vals], dtype=sub.dtype)
        sub.buffer = bytearray(arr.tobytes())
        u._data_list.append(ULog.Data(sub))
    u.write_ulog(out)


def write_crazyflie(d, out):
    cols = ["timeTick", "stateX", "stateY", "stateZ", "stateVX", "stateVY", "stateVZ",
            "stateQX", "stateQY", "stateQZ", "stateQW", "target_x", "target_y", "target_z",
            "target_vx", "target_vy", "target_vz", "ctrl_pitch", "ctrl_roll", "ctrl_vz"]
    lines = [",".join(cols)]
    t = d["t_s"]
    ground = 100
    for k in range(ground):
        tick = 12345 + 10 * k
        lines.append(",".join([str(tick)] + ["0.0"] * 6 + ["0.0", "0.0", "0.0", "1.0"]
                              + ["0.0"] * 9))
    for i in range(len(t)):
        tick = 12345 + 10 * ground + int(round(t[i] * 1000))
        vals = [d[c][i] for c in ("x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s",
                                  "qx", "qy", "qz", "qw", "ref_x_m", "ref_y_m", "ref_z_m",
                                  "ref_vx_m_s", "ref_vy_m_s", "ref_vz_m_s")]
        vals += [-math.degrees(d["cmd_pitch_rad"][i]), math.degrees(d["cmd_roll_rad"][i]),
                 d["cmd_vz_m_s"][i]]
        lines.append(",".join([str(tick)] + [repr(float(v)) for v in vals]))
    with open(out, "w") as f:
        f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    kind, src, dst = sys.argv[1:4]
    data = read_fly(src)
    if kind == "ulog":
        rest = sys.argv[4:]
        thrust = (float(rest[1]), float(rest[2])) if rest[:1] == ["--thrust"] else None
        write_ulog(data, dst, thrust, "--tracking" in rest)
    else:
        write_crazyflie(data, dst)
