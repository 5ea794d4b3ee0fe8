#!/usr/bin/env python3
"""A thrust-commanded flight of `dnnctl fly` (its `cmd_vz_m_s` is the collective thrust, N)
rewritten by pandas in the PX4-like throttle layout of docs/formats.md
(`<!-- layout: px4_throttle -->`), for tests/interop/csv_thrust.rs:

  make_thrust_csv.py FLY.csv OUT.csv HOVER_THROTTLE HOVER_N

Columns: timestamp (us), x, y, z, vx, vy, vz, qx, qy, qz, qw, x_sp, y_sp, z_sp, vx_sp, vy_sp,
vz_sp, pitch_sp, roll_sp, thrust_n (the thrust as flown, N) and throttle (thrust_n / HOVER_N
* HOVER_THROTTLE: the normalised thrust an autopilot logs).
"""
import sys

import pandas as pd

NAMES = {
    "x_m": "x", "y_m": "y", "z_m": "z",
    "vx_m_s": "vx", "vy_m_s": "vy", "vz_m_s": "vz",
    "qx": "qx", "qy": "qy", "qz": "qz", "qw": "qw",
    "ref_x_m": "x_sp", "ref_y_m": "y_sp", "ref_z_m": "z_sp",
    "ref_vx_m_s": "vx_sp", "ref_vy_m_s": "vy_sp", "ref_vz_m_s": "vz_sp",
    "cmd_pitch_rad": "pitch_sp", "cmd_roll_rad": "roll_sp", "cmd_vz_m_s": "thrust_n",
}


def main():
    fly, out = sys.argv[1], sys.argv[2]
    hover_throttle, hover_n = float(sys.argv[3]), float(sys.argv[4])
    d = pd.read_csv(fly, float_precision="round_trip")
    o = pd.DataFrame({new: d[old] for old, new in NAMES.items()})
    o.insert(0, "timestamp", (d["t_s"] * 1e6).round().astype("int64"))
    o["throttle"] = o["thrust_n"] / hover_n * hover_throttle
    o.to_csv(out, index=False)


if __name__ == "__main__":
    main()
