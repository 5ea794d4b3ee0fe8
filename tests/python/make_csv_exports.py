#!/usr/bin/env python3
"""Writes flight exports as third-party tools lay them out, for the CSV mapping tests:

  make_csv_exports.py crazyflie OUT.csv [SECONDS]   a cflib / crazyflie-suite style log
  make_csv_exports.py ulog2csv LOG.ulg DIR  pyulog's ulog2csv: one CSV per topic instance

The Crazyflie log, 100 Hz, 30 s (or SECONDS): timeTick in ms (from 12345), stateX/Y/Z (m), stateYaw in
degrees (40 + 30 sin(0.2 t)), stateVX/VY/VZ (world, m/s), target_x/y/z and target_vx/vy/vz,
ctrl_pitch and ctrl_roll in degrees (ctrl_pitch positive nose up, the opposite of dnnctl's
pitch command), ctrl_vz (m/s). The first 2 s on the ground (target all zero), one empty cell
(stateX at row 1000), and a last row cut in the middle of a number.
"""
import math
import sys


def crazyflie(out, seconds=30.0):
    cols = ["timeTick", "stateX", "stateY", "stateZ", "stateYaw", "stateVX", "stateVY", "stateVZ",
            "target_x", "target_y", "target_z", "target_vx", "target_vy", "target_vz",
            "ctrl_pitch", "ctrl_roll", "ctrl_vz"]
    lines = [",".join(cols)]
    for k in range(int(seconds * 100)):
        t = k / 100.0
        tick = 12345 + 10 * k
        if t < 2.0:
            row = [tick] + [0.0] * 4 + [0.0] * 3 + [0.0] * 6 + [0.0] * 3
        else:
            s = t - 2.0
            ref = (0.8 * math.cos(0.4 * s), 0.8 * math.sin(0.4 * s), 1.0 + 0.1 * math.sin(0.5 * s))
            vref = (-0.32 * math.sin(0.4 * s), 0.32 * math.cos(0.4 * s), 0.05 * math.cos(0.5 * s))
            p = (ref[0] - 0.05 * math.sin(0.9 * s), ref[1] + 0.04 * math.cos(0.7 * s), ref[2] - 0.03)
            v = (vref[0] - 0.045 * math.cos(0.9 * s), vref[1] - 0.028 * math.sin(0.7 * s), vref[2])
            yaw_deg = 40.0 + 30.0 * math.sin(0.2 * t)
            y = math.radians(yaw_deg)
            c, sn = math.cos(y), math.sin(y)
            e = (ref[0] - p[0], ref[1] - p[1], ref[2] - p[2])
            ex, ey = c * e[0] + sn * e[1], -sn * e[0] + c * e[1]
            pitch_deg = -math.degrees(0.4 * ex + 0.01 * math.sin(1.1 * t))  # nose up positive
            roll_deg = math.degrees(-0.4 * ey)
            row = [tick, *p, yaw_deg, *v, *ref, *vref, pitch_deg, roll_deg, 0.9 * e[2] + vref[2]]
        cells = [str(row[0])] + [repr(round(float(x), 9)) for x in row[1:]]
        if k == 1000:
            cells[1] = ""
        lines.append(",".join(cells))
    text = "\n".join(lines) + "\n"
    cut = text.rstrip("\n").rfind(",") + 3  # inside the last row's last number
    with open(out, "w") as f:
        f.write(text[:cut])


def ulog2csv(log, out):
    import os
    from pyulog.ulog2csv import convert_ulog2csv
    os.makedirs(out, exist_ok=True)
    convert_ulog2csv(log, None, out, ",", None, None)


if __name__ == "__main__":
    if sys.argv[1] == "crazyflie":
        crazyflie(sys.argv[2], *(float(x) for x in sys.argv[3:4]))
    else:
        ulog2csv(sys.argv[2], sys.argv[3])
