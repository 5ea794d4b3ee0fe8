#!/usr/bin/env python3
"""Writes an N-step ROS 2 MCAP with Foxglove's writer (`mcap-ros2-support`), the input of the
MCAP decoding benchmark (docs/benchmarks.md).

Each of the N control steps (100 Hz) writes three messages in `dnnctl fly`'s conventions
(docs/formats.md), so the file has 3 N messages and `dnnctl ingest` can read it too:

- `/odom`      `nav_msgs/msg/Odometry`   a vehicle flying a 1 m circle at 1 m/s, 5 cm behind;
- `/reference` `nav_msgs/msg/Odometry`   the circle;
- `/cmd_vel`   `geometry_msgs/msg/Twist` pitch, roll, vertical-velocity command.

Profile `ros2`, schema encoding `ros2msg`, CDR, zstd chunks (the writer's defaults).

    python bench/peers/write_ros2.py peer.mcap 200000     # 600,000 messages
"""

import math
import sys
import time

from mcap_ros2.writer import Writer

HEADER = """uint32 sec
uint32 nanosec"""

STD_HEADER = """builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
""" + HEADER

VECTOR3 = """float64 x
float64 y
float64 z"""

TWIST = """Vector3 linear
Vector3 angular
================================================================================
MSG: geometry_msgs/Vector3
""" + VECTOR3

ODOMETRY = """std_msgs/Header header
string child_frame_id
geometry_msgs/PoseWithCovariance pose
geometry_msgs/TwistWithCovariance twist
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
""" + HEADER + """
================================================================================
MSG: geometry_msgs/PoseWithCovariance
Pose pose
float64[36] covariance
================================================================================
MSG: geometry_msgs/Pose
Point position
Quaternion orientation
================================================================================
MSG: geometry_msgs/Point
float64 x
float64 y
float64 z
================================================================================
MSG: geometry_msgs/Quaternion
float64 x
float64 y
float64 z
float64 w
================================================================================
MSG: geometry_msgs/TwistWithCovariance
Twist twist
float64[36] covariance
================================================================================
MSG: geometry_msgs/Twist
Vector3 linear
Vector3 angular
================================================================================
MSG: geometry_msgs/Vector3
""" + VECTOR3

ZERO36 = [0.0] * 36


def stamp(t):
    sec = int(t)
    return {"sec": sec, "nanosec": int(round((t - sec) * 1e9))}


def odometry(t, phase):
    a = t - phase  # 1 m circle at 1 m/s: angle = t
    return {
        "header": {"stamp": stamp(t), "frame_id": "world"},
        "child_frame_id": "base_link",
        "pose": {
            "pose": {
                "position": {"x": math.cos(a), "y": math.sin(a), "z": 2.0},
                "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
            },
            "covariance": ZERO36,
        },
        # yaw 0: the body frame is the world frame
        "twist": {
            "twist": {
                "linear": {"x": -math.sin(a), "y": math.cos(a), "z": 0.0},
                "angular": {"x": 0.0, "y": 0.0, "z": 0.0},
            },
            "covariance": ZERO36,
        },
    }


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: write_ros2.py OUT.mcap STEPS")
    out, steps = sys.argv[1], int(sys.argv[2])
    started = time.perf_counter()
    with open(out, "wb") as f:
        w = Writer(f)
        odom = w.register_msgdef("nav_msgs/msg/Odometry", ODOMETRY)
        twist = w.register_msgdef("geometry_msgs/msg/Twist", TWIST)
        for k in range(steps):
            t = k / 100.0
            ns = k * 10_000_000
            w.write_message("/odom", odom, odometry(t, 0.05), log_time=ns, publish_time=ns, sequence=k)
            w.write_message("/reference", odom, odometry(t, 0.0), log_time=ns, publish_time=ns, sequence=k)
            cmd = {
                "linear": {"x": 0.1 * math.sin(t), "y": -0.1 * math.cos(t), "z": 0.0},
                "angular": {"x": 0.0, "y": 0.0, "z": 0.0},
            }
            w.write_message("/cmd_vel", twist, cmd, log_time=ns, publish_time=ns, sequence=k)
        w.finish()
    print(f"wrote {out}: {3 * steps} messages ({steps} steps) in {time.perf_counter() - started:.1f} s")


if __name__ == "__main__":
    main()
