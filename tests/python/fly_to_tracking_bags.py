#!/usr/bin/env python3
"""Rewrites a simulated flight (a `dnnctl fly` CSV of a known vehicle) as a tracking log in a
ROS container: the measured pose and the reference, no command topic (for
tests/interop/tracking_bags.rs):

  fly_to_tracking_bags.py FORMAT FLY.csv OUT [--drop pose|reference] [--velocity-topic]

  mcap   Foxglove's mcap-ros2-support writer (CDR, zstd): /pose and /reference
         (geometry_msgs/msg/PoseStamped), dnnctl fly's names
  bag    rosbags' ROS 1 bag writer: /vicon/cf/cf (geometry_msgs/TransformStamped, as
         vicon_bridge publishes it) and /cf/setpoint (geometry_msgs/PoseStamped)
  db3    rosbags' rosbag2 writer, sqlite3 storage (a folder with metadata.yaml): /odom
         (nav_msgs/msg/Odometry, child frame base_link, the twist in the body frame) and
         /reference (geometry_msgs/msg/PoseStamped)

Every row of the fly CSV is a message of each topic, stamped (header and log time) with the
row's time after a wall-clock epoch; the pose has the row's measured position and attitude,
the reference the reference position. `--drop pose` (or `reference`) leaves that topic out
(a log that is not even a tracking log); `--velocity-topic` adds the measured velocity as a
geometry_msgs/TwistStamped on /mocap/velocity (a type a command could have). Written by the
third-party writers from the CSV's columns (read with the csv module), not by dnnctl.
"""
import sys

import numpy as np

from fly_to_px4 import read_fly
from make_logs import r2_pose_stamped, r2_twist_stamped

T0_NS = 1_700_000_000 * 10**9


def rows(d):
    """Per row: (ns, position, attitude x y z w, reference position, world velocity)."""
    out = []
    for i in range(len(d["t_s"])):
        at = lambda *cols: tuple(float(d[c][i]) for c in cols)
        out.append((T0_NS + int(round(d["t_s"][i] * 1e9)), at("x_m", "y_m", "z_m"),
                    at("qx", "qy", "qz", "qw"), at("ref_x_m", "ref_y_m", "ref_z_m"),
                    at("vx_m_s", "vy_m_s", "vz_m_s")))
    return out


def body_velocity(q, v):
    """The world velocity v in the body frame of the attitude q (x, y, z, w): R^T v."""
    x, y, z, w = q
    r = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    return r.T @ np.array(v)


def write_mcap(d, out, drop, velocity):
    from mcap_ros2.writer import Writer
    with open(out, "wb") as f:
        w = Writer(f)
        ps = w.register_msgdef("geometry_msgs/msg/PoseStamped", r2_pose_stamped())
        ts = w.register_msgdef("geometry_msgs/msg/TwistStamped", r2_twist_stamped())
        for n, p, q, r, v in rows(d):
            hdr = {"stamp": {"sec": n // 10**9, "nanosec": n % 10**9}, "frame_id": "world"}
            pose = lambda pos, att: {"header": hdr, "pose": {
                "position": dict(zip("xyz", pos)), "orientation": dict(zip("xyzw", att))}}
            if drop != "pose":
                w.write_message("/pose", ps, pose(p, q), log_time=n, publish_time=n)
            if drop != "reference":
                w.write_message("/reference", ps, pose(r, (0.0, 0.0, 0.0, 1.0)), log_time=n,
                                publish_time=n)
            if velocity:
                tw = {"header": hdr, "twist": {"linear": dict(zip("xyz", v)),
                                               "angular": {"x": 0.0, "y": 0.0, "z": 0.0}}}
                w.write_message("/mocap/velocity", ts, tw, log_time=n, publish_time=n)
        w.finish()


def rosbags_types(ts):
    g = lambda n: ts.types[n if "/" in n else "geometry_msgs/msg/" + n]
    vec = lambda v: g("Vector3")(x=v[0], y=v[1], z=v[2])
    quat = lambda q: g("Quaternion")(x=q[0], y=q[1], z=q[2], w=q[3])
    return g, vec, quat


PS, TS = "geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/TwistStamped"


def write_ref_and_velocity(w, conns, ser, types, hdr, n, r, v):
    """The reference (PoseStamped) and the velocity (TwistStamped) of one row, to the
    connections "ref" and "vel" that are there, serialized by `ser`."""
    g, vec, quat = types
    if "ref" in conns:
        m = g("PoseStamped")(header=hdr, pose=g("Pose")(
            position=g("Point")(x=r[0], y=r[1], z=r[2]), orientation=quat((0.0, 0.0, 0.0, 1.0))))
        w.write(conns["ref"], n, ser(m, PS))
    if "vel" in conns:
        m = g("TwistStamped")(header=hdr, twist=g("Twist")(linear=vec(v), angular=vec((0.0, 0.0, 0.0))))
        w.write(conns["vel"], n, ser(m, TS))


def connections(w, ts, roles, drop, velocity):
    """The connections `{role: connection}` of the roles `(role, topic, type)` but `drop`'s,
    and "vel" (/mocap/velocity) with `velocity`."""
    dropped = {"pose": "pose", "reference": "ref"}.get(drop)
    roles = [x for x in roles if x[0] != dropped] + ([("vel", "/mocap/velocity", TS)] if velocity else [])
    return {role: w.add_connection(topic, ty, typestore=ts) for role, topic, ty in roles}


def write_bag(d, out, drop, velocity):
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS1_NOETIC)
    types = rosbags_types(ts)
    g, vec, quat = types
    with Writer(out) as w:
        conns = connections(w, ts, [("pose", "/vicon/cf/cf", "geometry_msgs/msg/TransformStamped"),
                                    ("ref", "/cf/setpoint", PS)], drop, velocity)
        for seq, (n, p, q, r, v) in enumerate(rows(d)):
            hdr = g("std_msgs/msg/Header")(seq=seq, stamp=g("builtin_interfaces/msg/Time")(
                sec=n // 10**9, nanosec=n % 10**9), frame_id="world")
            if "pose" in conns:
                m = g("TransformStamped")(header=hdr, child_frame_id="cf", transform=g("Transform")(
                    translation=vec(p), rotation=quat(q)))
                w.write(conns["pose"], n, ts.serialize_ros1(m, "geometry_msgs/msg/TransformStamped"))
            write_ref_and_velocity(w, conns, ts.serialize_ros1, types, hdr, n, r, v)


def write_db3(d, out, drop, velocity):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS2_HUMBLE)
    types = rosbags_types(ts)
    g, vec, quat = types
    zero = np.zeros(36)
    with Writer(out, version=8, storage_plugin=StoragePlugin.SQLITE3) as w:
        conns = connections(w, ts, [("pose", "/odom", "nav_msgs/msg/Odometry"),
                                    ("ref", "/reference", PS)], drop, velocity)
        for n, p, q, r, v in rows(d):
            hdr = g("std_msgs/msg/Header")(stamp=g("builtin_interfaces/msg/Time")(
                sec=n // 10**9, nanosec=n % 10**9), frame_id="world")
            if "pose" in conns:
                pose = g("Pose")(position=g("Point")(x=p[0], y=p[1], z=p[2]), orientation=quat(q))
                tw = g("Twist")(linear=vec(body_velocity(q, v)), angular=vec((0.0, 0.0, 0.0)))
                m = ts.types["nav_msgs/msg/Odometry"](
                    header=hdr, child_frame_id="base_link",
                    pose=g("PoseWithCovariance")(pose=pose, covariance=zero),
                    twist=g("TwistWithCovariance")(twist=tw, covariance=zero))
                w.write(conns["pose"], n, ts.serialize_cdr(m, "nav_msgs/msg/Odometry"))
            write_ref_and_velocity(w, conns, ts.serialize_cdr, types, hdr, n, r, v)


if __name__ == "__main__":
    fmt, src, dst = sys.argv[1:4]
    rest = sys.argv[4:]
    drop = rest[rest.index("--drop") + 1] if "--drop" in rest else None
    write = {"mcap": write_mcap, "bag": write_bag, "db3": write_db3}[fmt]
    write(read_fly(src), dst, drop, "--velocity-topic" in rest)
