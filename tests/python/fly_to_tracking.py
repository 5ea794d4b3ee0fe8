#!/usr/bin/env python3
"""Rewrites a simulated flight (a `dnnctl fly` CSV of a known vehicle) as a Crazyflie tracking
log: pose and reference, no commands, in the layout crazyflie-suite's `flight/FileLogger.py`
writes (for tests/interop/tracking.rs):

  fly_to_tracking.py FLY.csv OUT.csv

Read and written by pandas (and scipy's Rotation for the Euler angles), not by dnnctl. The
layout, one row per log callback, cells separated by ", " as FileLogger writes them:

  timeTick                          cflib's log timestamp, ms since boot (integers, from 12345)
  roll, pitch, yaw                  stabilizer.roll/pitch/yaw in degrees, ZYX; the pitch with
                                    the Crazyflie's legacy sign (positive nose up: minus the
                                    ZYX pitch of a body x forward, y left, z up)
  stateX, stateY, stateZ            stateEstimate.x/y/z, m (world: x forward, y left, z up)
  stateVX, stateVY, stateVZ         stateEstimate.vx/vy/vz, m/s (world)
  targetX, ..., targetVZ            ctrltarget.x/y/z/vx/vy/vz, the setpoint flown (m, m/s)

The first second is on the ground (state and targets zero, level) before the flight, as a
log started before take-off records it. There is no command column: a tracking log.
"""
import sys

import numpy as np
import pandas as pd
from scipy.spatial.transform import Rotation

GROUND_ROWS = 100
FIRST_TICK_MS = 12345


def tracking(fly):
    yaw, pitch, roll = Rotation.from_quat(fly[["qx", "qy", "qz", "qw"]].to_numpy()).as_euler(
        "ZYX", degrees=True
    ).T
    flight = pd.DataFrame(
        {
            "timeTick": FIRST_TICK_MS + 10 * GROUND_ROWS + np.round(fly["t_s"] * 1000).astype(int),
            "roll": roll,
            "pitch": -pitch,
            "yaw": yaw,
            "stateX": fly["x_m"],
            "stateY": fly["y_m"],
            "stateZ": fly["z_m"],
            "stateVX": fly["vx_m_s"],
            "stateVY": fly["vy_m_s"],
            "stateVZ": fly["vz_m_s"],
            "targetX": fly["ref_x_m"],
            "targetY": fly["ref_y_m"],
            "targetZ": fly["ref_z_m"],
            "targetVX": fly["ref_vx_m_s"],
            "targetVY": fly["ref_vy_m_s"],
            "targetVZ": fly["ref_vz_m_s"],
        }
    )
    ground = pd.DataFrame(0.0, index=range(GROUND_ROWS), columns=flight.columns)
    ground["timeTick"] = FIRST_TICK_MS + 10 * np.arange(GROUND_ROWS)
    return pd.concat([ground, flight], ignore_index=True)


if __name__ == "__main__":
    src, dst = sys.argv[1:3]
    text = tracking(pd.read_csv(src)).to_csv(index=False, float_format="%.9g")
    # FileLogger separates its cells by ", ".
    with open(dst, "w") as f:
        f.write(text.replace(",", ", "))
