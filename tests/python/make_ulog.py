#!/usr/bin/env python3
"""Writes a synthetic PX4 flight as a ULog file with pyulog's writer (ULog.write_ulog), not
dnnctl, for the ULog interop tests:

  make_ulog.py OUT.ulg [--no-heading] [--appended] [--attitude] [--seconds S]

The flight (PX4's frames: NED world, FRD body), 40 s, yawed (heading 1.2 + 0.5 sin(0.2 t) rad):
vehicle_local_position at 100 Hz (instance 0; an instance 1 with other values that must not
be read; xy_valid false for 0.3 s at 25 s), trajectory_setpoint at 50 Hz (NaN from 12 to
15 s: a manual stretch), vehicle_local_position_setpoint at 100 Hz (not published in the
manual stretch) whose vz is a P-loop's output, vehicle_attitude_setpoint at 100 Hz (q_d from a
PD-like law in the heading frame, with PX4 v1.13's roll_body/pitch_body/yaw_body beside it,
trailing padding as PX4 has), vehicle_status at 2 Hz
(POSCTL, MANUAL, POSCTL, OFFBOARD), and a 400 ms logger dropout at 20 s (no data, one
dropout message). --no-heading leaves the heading field out; --appended moves the last 10 s
into an appended-data part (DATA_APPENDED flag and offset), as PX4 writes it after a crash.
--attitude adds vehicle_attitude at 200 Hz (3 and 8 ms after each pose sample), yawed by the
heading and tilted (pitch 0.35 sin(0.9 t), roll 0.3 sin(0.6 t + 0.5), FRD in NED), not
published from 31 to 31.5 s.
"""
import math
import struct
import sys

import numpy as np
from pyulog import ULog

T0_US = 5_000_000  # boot time of the first sample, us
DURATION = 40.0

FORMATS = {
    "vehicle_local_position": "uint64_t timestamp;uint64_t timestamp_sample;bool xy_valid;"
    "bool z_valid;bool v_xy_valid;bool v_z_valid;float x;float y;float z;float vx;float vy;"
    "float vz;float heading;uint8_t[4] _padding0;",
    "trajectory_setpoint": "uint64_t timestamp;float[3] position;float[3] velocity;"
    "float[3] acceleration;float[3] jerk;float yaw;float yawspeed;",
    "vehicle_local_position_setpoint": "uint64_t timestamp;float x;float y;float z;float vx;"
    "float vy;float vz;float[3] acceleration;float[3] thrust;float yaw;float yawspeed;",
    "vehicle_attitude_setpoint": "uint64_t timestamp;float roll_body;float pitch_body;"
    "float yaw_body;float yaw_sp_move_rate;float[4] q_d;"
    "float[3] thrust_body;bool reset_integral;bool fw_control_yaw_wheel;uint8_t[2] _padding0;",
    "vehicle_status": "uint64_t timestamp;uint64_t armed_time;uint8_t nav_state;"
    "uint8_t arming_state;uint8_t[6] _padding0;",
}
# PX4 v1.14's msg/VehicleAttitude.msg.
ATTITUDE_FORMAT = ("uint64_t timestamp;uint64_t timestamp_sample;float[4] q;"
                   "float[4] delta_q_reset;uint8_t quat_reset_counter;uint8_t[7] _padding0;")


def attitude_frd(t):
    """(roll, pitch, yaw) of the body, FRD in NED, rad."""
    return 0.3 * math.sin(0.6 * t + 0.5), 0.35 * math.sin(0.9 * t), heading(t)


def heading(t):
    return 1.2 + 0.5 * math.sin(0.2 * t)


def ref_enu(t):
    p = (math.cos(0.5 * t), math.sin(0.5 * t), 1.0 + 0.2 * math.sin(0.3 * t))
    v = (-0.5 * math.sin(0.5 * t), 0.5 * math.cos(0.5 * t), 0.06 * math.cos(0.3 * t))
    return p, v


def pose_enu(t):
    p, v = ref_enu(t - 0.4)
    return (p[0] + 0.05 * math.sin(1.3 * t), p[1], p[2]), v


def ned(v):
    return (v[1], v[0], -v[2])


def quat_zyx(yaw, pitch, roll):
    """(w, x, y, z) of the ZYX Euler angles, as PX4's matrix::Quatf(Eulerf) makes it."""
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


def in_dropout(t):
    return 20.0 < t < 20.4


def manual(t):
    return 12.0 <= t < 15.0


def main():
    global DURATION
    out = sys.argv[1]
    if "--seconds" in sys.argv:  # a longer flight (the benchmark's 3 minutes)
        DURATION = float(sys.argv[sys.argv.index("--seconds") + 1])
    no_heading = "--no-heading" in sys.argv
    appended = "--appended" in sys.argv
    with_attitude = "--attitude" in sys.argv
    formats = dict(FORMATS)
    if with_attitude:
        formats["vehicle_attitude"] = ATTITUDE_FORMAT
    if no_heading:
        formats["vehicle_local_position"] = formats["vehicle_local_position"].replace(
            "float heading;", "float _unused;")
    u = ULog(None)
    u._file_version = 1
    u._start_timestamp = T0_US - 1000
    u._msg_info_dict = {"sys_name": "PX4", "ver_hw": "SITL"}
    u._msg_info_dict_types = {"sys_name": "char[3]", "ver_hw": "char[4]"}
    for name, f in formats.items():
        u._message_formats[name] = ULog.MessageFormat((name + ":" + f).encode(), None)
    rows = {}

    def add(name, multi_id, values):
        rows.setdefault((name, multi_id), []).append(values)

    for k in range(int(DURATION * 100)):
        t = k / 100.0
        if in_dropout(t):
            continue
        ts = T0_US + round(t * 1e6)
        p, v = pose_enu(t)
        valid = not (25.0 <= t < 25.3)
        h = heading(t)
        add("vehicle_local_position", 0, (ts, ts - 800, valid, True, True, True, *ned(p), *ned(v), h))
        for dt_us in (3000, 8000):
            ta = t + dt_us * 1e-6
            if with_attitude and not (31.0 <= ta < 31.5):
                r_, p_, y_ = attitude_frd(ta)
                add("vehicle_attitude", 0, (ts + dt_us, ts + dt_us - 500, *quat_zyx(y_, p_, r_),
                                            0.0, 0.0, 0.0, 0.0, 0))
        add("vehicle_local_position", 1, (ts + 300, ts, True, True, True, True, 100.0, -50.0, 3.0,
                                          1.0, 1.0, 1.0, 0.0))
        # The attitude setpoint from a PD-like law on the heading-frame error; the z loop's
        # velocity setpoint from the same cycle.
        r, rv = ref_enu(t)
        yaw_enu = math.pi / 2 - h
        c, s = math.cos(yaw_enu), math.sin(yaw_enu)
        e = (r[0] - p[0], r[1] - p[1], r[2] - p[2])
        ex, ey = c * e[0] + s * e[1], -s * e[0] + c * e[1]
        pitch_cmd = 0.3 * ex + 0.02 * math.sin(0.7 * t)
        roll_cmd = -0.3 * ey
        vz_up = 0.8 * e[2] + rv[2]
        q = quat_zyx(h, -pitch_cmd, roll_cmd)
        tsa = ts + 2000
        add("vehicle_attitude_setpoint", 0, (tsa, roll_cmd, -pitch_cmd, h, 0.0, *q, 0.0, 0.0,
                                             -0.5 - 0.1 * e[2], False, False))
        if not manual(t):
            add("vehicle_local_position_setpoint", 0, (tsa - 100, *ned(r), 0.0, 0.0, -vz_up,
                                                       0.0, 0.0, 0.0, 0.0, 0.0, -0.5, h, 0.0))
        if k % 2 == 0:
            if manual(t):
                add("trajectory_setpoint", 0, (ts + 500, *([math.nan] * 12), math.nan, math.nan))
            else:
                add("trajectory_setpoint", 0, (ts + 500, *ned(r), *ned(rv), 0, 0, 0, 0, 0, 0, h, 0.0))
        if k % 50 == 0:
            mode = 0 if manual(t) else (14 if t >= 30.0 else 2)
            add("vehicle_status", 0, (ts + 10, T0_US, mode, 2))
    msg_id = 0
    for (name, multi_id), vals in sorted(rows.items()):
        body = struct.pack("<BH", multi_id, msg_id) + name.encode()
        sub = ULog._MessageAddLogged(body, None, u._message_formats)
        arr = np.array([tuple(v) for v in vals], dtype=sub.dtype)
        sub.buffer = bytearray(arr.tobytes())
        u._data_list.append(ULog.Data(sub))
        msg_id += 1
    u._dropouts.append(ULog.MessageDropout(struct.pack("<H", 400), None, T0_US + 20_000_000))
    if not appended:
        u.write_ulog(out)
        return
    # The last 10 s as appended data: write the first 30 s, then the rest's data messages
    # after it, and point the flag bits at them.
    cut = T0_US + 30_000_000
    late = []
    for d in u._data_list:
        ts = d.data["timestamp"]
        late.append({k: v[ts >= cut] for k, v in d.data.items()})
        for k in d.data:
            d.data[k] = d.data[k][ts < cut]
    u.write_ulog(out)
    with open(out, "rb") as f:
        b = bytearray(f.read())
    # A cut message at the end of the first part, as a crash leaves it.
    b += struct.pack("<HB", 60, ord("D")) + b"\x00" * 10
    extra = []
    for d, data in zip(u._data_list, late):
        n = len(data["timestamp"])
        for i in range(n):
            payload = struct.pack("<H", d.msg_id)
            for fd in d.field_data:
                code = ULog._UNPACK_TYPES[fd.type_str][0]
                payload += struct.pack("<" + code, data[fd.field_name][i])
            extra.append((int(data["timestamp"][i]), struct.pack("<HB", len(payload), ord("D")) + payload))
    extra.sort(key=lambda x: x[0])
    appended_at = len(b)
    for _, m in extra:
        b += m
    # Flag bits: the first message after the 16-byte header (3-byte header, 8 compat flags,
    # 8 incompat flags, 3 offsets).
    assert b[18] == ord("B")
    b[19 + 8] |= 1
    b[19 + 16:19 + 24] = struct.pack("<Q", appended_at)
    with open(out, "wb") as f:
        f.write(b)


if __name__ == "__main__":
    main()
