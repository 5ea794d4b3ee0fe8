#!/usr/bin/env python3
"""Writes the same synthetic PID-like flight with third-party libraries, not dnnctl, for the
ingest interop tests:

  make_logs.py ros2 OUT.mcap      Foxglove's mcap-ros2-support writer (CDR, zstd)
  make_logs.py ros1 OUT.mcap      mcap-ros1-support writer (ros1msg, what `mcap convert` makes)
  make_logs.py rosbags OUT_DIR    rosbags' rosbag2 writer, MCAP storage (a folder with metadata.yaml)
  make_logs.py json OUT.mcap      plain mcap writer, JSON channels with jsonschema schemas
  make_logs.py lz4 OUT.mcap       like ros2, lz4 chunks; `none` the same uncompressed
  make_logs.py bag1 OUT.bag [none|bz2|lz4 [SECONDS [CAMERA_BYTES]]]
                                  rosbags' ROS 1 bag writer, the paper's Bebop 2 + Vicon topics
                                  (/vicon/bebop/bebop TransformStamped, /bebop/odom Odometry,
                                  /bebop/cmd_vel Twist) and a 30 Hz CompressedImage camera
  make_logs.py db3 OUT_DIR [none|file|message]
                                  rosbags' rosbag2 writer, sqlite3 storage (zstd compression);
                                  `db3-humble` also empties message_definitions (as Humble's)
  make_logs.py mcap2 OUT_DIR [none|file|message]
                                  the same with MCAP storage
  make_logs.py transform OUT.mcap like ros2, the pose as vicon_bridge publishes it:
                                  geometry_msgs/TransformStamped on /vicon/quad/quad
  make_logs.py odom-FMT OUT CHILD the pose as nav_msgs/Odometry on /odom with child_frame_id
                                  CHILD (`-` for empty; the twist is in the body frame unless
                                  CHILD is empty or `world`, the header's frame_id), /reference,
                                  /cmd_vel; FMT is bag1 (rosbags' ROS 1 bag), db3 (rosbags'
                                  rosbag2 sqlite3, CDR) or ros1mcap (rosbags' ROS 1
                                  serialization in an MCAP with ros1msg schemas) or json (JSON
                                  channels; an empty child_frame_id left out); a 4th
                                  argument `late` adds three pose messages written at 20 s
                                  with the times of 18 s (a clock going back); `nan` puts
                                  non-finite values in six messages (NAN_POSES, NAN_COMMANDS:
                                  NaN, or null in JSON), `nancmd` makes every command NaN
  make_logs.py tf-FMT OUT         the same with the pose on /tf (tf2_msgs/TFMessage) as child
                                  frame `quad`, among `camera` (fixed, 2 per message with
                                  quad), `odom` (a message of its own, 30 Hz) and `marker`
                                  (quad's position with an unset, all-zero rotation); a 3rd
                                  argument `bad` makes one /tf message at 15 s garbage,
                                  `nan` quad's translation x NaN at 5 s; `tfref` moves the
                                  reference from /reference to /tf, child frame `target`

The flight: motion capture at 240 Hz with a changing yaw and a 0.5 s dropout at 10 s, a
reference at 100 Hz, commands at 100 Hz offset by 2 ms, u = K e in the heading frame plus a
small known term, so the control signs are +, -, + for x, y, z. Topics have no dnnctl names
(except where a test asks for them), so the roles are picked by flags or mapping.
"""
import json
import math
import sys

import numpy as np

SEP = "=" * 80 + "\n"
R2 = {
    "builtin_interfaces/Time": "int32 sec\nuint32 nanosec\n",
    "std_msgs/Header": "builtin_interfaces/Time stamp\nstring frame_id\n",
    "geometry_msgs/Point": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/Quaternion": "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
    "geometry_msgs/Pose": "Point position\nQuaternion orientation\n",
    "geometry_msgs/Vector3": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/Twist": "Vector3  linear\nVector3  angular\n",
}
R1 = dict(R2)
R1["std_msgs/Header"] = "uint32 seq\ntime stamp\nstring frame_id\n"
R1["geometry_msgs/Quaternion"] = "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n"
del R1["builtin_interfaces/Time"]


def msgdef(defs, main, deps):
    return main + "".join(SEP + "MSG: " + d + "\n" + defs[d] for d in deps)


def r2_pose_stamped():
    return msgdef(R2, "std_msgs/Header header\nPose pose\n",
                  ["std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/Pose",
                   "geometry_msgs/Point", "geometry_msgs/Quaternion"])


def r2_twist_stamped():
    return msgdef(R2, "std_msgs/Header header\nTwist twist\n",
                  ["std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/Twist",
                   "geometry_msgs/Vector3"])


def r1_pose_stamped():
    return msgdef(R1, "Header header\nPose pose\n",
                  ["std_msgs/Header", "geometry_msgs/Pose", "geometry_msgs/Point",
                   "geometry_msgs/Quaternion"])


def r1_twist():
    return msgdef(R1, R1["geometry_msgs/Twist"], ["geometry_msgs/Vector3"])


T0 = 1_700_000_000  # a wall-clock epoch, as real logs have


def flight(duration=30.0):
    """Returns (poses, refs, cmds): lists of (t, ...) in seconds since T0."""
    poses, refs, cmds = [], [], []
    for i in range(int(duration * 240)):
        t = i / 240.0
        if 10.0 < t < 10.5:
            continue  # dropout
        yaw = 0.5 * math.sin(0.2 * t)
        p = (math.cos(0.5 * t - 0.2), math.sin(0.5 * t - 0.2), 1.0 + 0.2 * math.sin(0.3 * t - 0.1))
        poses.append((t, p, (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))))
    for k in range(int(duration * 100)):
        t = k / 100.0
        refs.append((t, (math.cos(0.5 * t), math.sin(0.5 * t), 1.0 + 0.2 * math.sin(0.3 * t))))
    for k in range(int(duration * 100)):
        t = k / 100.0 + 0.002
        yaw = 0.5 * math.sin(0.2 * t)
        ex = math.cos(0.5 * t) - math.cos(0.5 * t - 0.2)
        ey = math.sin(0.5 * t) - math.sin(0.5 * t - 0.2)
        ez = 0.2 * (math.sin(0.3 * t) - math.sin(0.3 * t - 0.1))
        c, s = math.cos(yaw), math.sin(yaw)
        hx, hy = c * ex + s * ey, -s * ex + c * ey
        cmds.append((t, (0.4 * hx + 0.01 * math.sin(3 * t), -0.4 * hy, 0.8 * ez)))
    return poses, refs, cmds


def flight_velocity(t, q, body):
    """The velocity of `flight()` at t (its derivative), in the world frame, or in the body
    frame of the yaw-only attitude q = (x, y, z, w) when `body`."""
    vw = np.array([-0.5 * math.sin(0.5 * t - 0.2), 0.5 * math.cos(0.5 * t - 0.2),
                   0.06 * math.cos(0.3 * t - 0.1)])
    if not body:
        return vw
    _, _, qz, qw = q
    yaw = 2 * math.atan2(qz, qw)
    c, s = math.cos(yaw), math.sin(yaw)
    return [c * vw[0] + s * vw[1], -s * vw[0] + c * vw[1], vw[2]]


def ns(t):
    return int(round((T0 + t) * 1e9))


def stamp2(t):
    n = ns(t)
    return {"sec": n // 10**9, "nanosec": n % 10**9}


def r2_transform_stamped():
    defs = dict(R2)
    defs["geometry_msgs/Transform"] = "Vector3 translation\nQuaternion rotation\n"
    return msgdef(defs, "std_msgs/Header header\nstring child_frame_id\nTransform transform\n",
                  ["std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/Transform",
                   "geometry_msgs/Vector3", "geometry_msgs/Quaternion"])


def write_ros2(out, compression="zstd", transform=False):
    from mcap.writer import CompressionType
    from mcap_ros2.writer import Writer
    poses, refs, cmds = flight()
    comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}[compression]
    with open(out, "wb") as f:
        w = Writer(f, compression=comp)
        ps = w.register_msgdef("geometry_msgs/msg/PoseStamped", r2_pose_stamped())
        tf = w.register_msgdef("geometry_msgs/msg/TransformStamped", r2_transform_stamped())
        ts = w.register_msgdef("geometry_msgs/msg/TwistStamped", r2_twist_stamped())
        events = [(t, 0, x) for x in poses for t in [x[0]]] + [(x[0], 1, x) for x in refs] + [(x[0], 2, x) for x in cmds]
        events.sort(key=lambda e: (e[0], e[1]))
        for t, kind, x in events:
            hdr = {"stamp": stamp2(t), "frame_id": "map"}
            if kind == 0 and transform:
                msg = {"header": hdr, "child_frame_id": "quad",
                       "transform": {"translation": dict(zip("xyz", x[1])),
                                     "rotation": dict(zip("xyzw", x[2]))}}
                w.write_message("/vicon/quad/quad", tf, msg, log_time=ns(t) + 1000, publish_time=ns(t))
            elif kind == 0:
                msg = {"header": hdr, "pose": {"position": dict(zip("xyz", x[1])),
                                               "orientation": dict(zip("xyzw", x[2]))}}
                w.write_message("/vicon/quad", ps, msg, log_time=ns(t) + 1000, publish_time=ns(t))
            elif kind == 1:
                msg = {"header": hdr, "pose": {"position": dict(zip("xyz", x[1])),
                                               "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}}
                w.write_message("/setpoint", ps, msg, log_time=ns(t) + 1000, publish_time=ns(t))
            else:
                msg = {"header": hdr, "twist": {"linear": dict(zip("xyz", x[1])),
                                                "angular": {"x": 0.0, "y": 0.0, "z": 0.0}}}
                w.write_message("/control/cmd", ts, msg, log_time=ns(t) + 1000, publish_time=ns(t))
        w.finish()


def write_ros1(out):
    from mcap_ros1._vendor.genpy.dynamic import generate_dynamic
    from mcap_ros1.writer import Writer
    PS = generate_dynamic("geometry_msgs/PoseStamped", r1_pose_stamped())["geometry_msgs/PoseStamped"]
    TW = generate_dynamic("geometry_msgs/Twist", r1_twist())["geometry_msgs/Twist"]
    from mcap_ros1._vendor.genpy.rostime import Time
    poses, refs, cmds = flight()
    with open(out, "wb") as f:
        w = Writer(f)
        events = [(x[0], 0, x) for x in poses] + [(x[0], 1, x) for x in refs] + [(x[0], 2, x) for x in cmds]
        events.sort(key=lambda e: (e[0], e[1]))
        for seq, (t, kind, x) in enumerate(events):
            if kind < 2:
                m = PS()
                n = ns(t)
                m.header.seq = seq
                m.header.stamp = Time(n // 10**9, n % 10**9)
                m.header.frame_id = "world"
                m.pose.position.x, m.pose.position.y, m.pose.position.z = x[1]
                q = x[2] if kind == 0 else (0.0, 0.0, 0.0, 1.0)
                (m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z,
                 m.pose.orientation.w) = q
                w.write_message("/mocap" if kind == 0 else "/reference_pose", m, log_time=ns(t), publish_time=ns(t))
            else:
                m = TW()
                m.linear.x, m.linear.y, m.linear.z = x[1]
                w.write_message("/cmd", m, log_time=ns(t), publish_time=ns(t))
        w.finish()


def write_rosbags(out, plugin=None, mode=None, seconds=30.0, camera_bytes=0, camera_hz=30.0, cameras=1):
    import os
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS2_HUMBLE)
    Odometry = ts.types["nav_msgs/msg/Odometry"]
    PoseStamped = ts.types["geometry_msgs/msg/PoseStamped"]
    TwistStamped = ts.types["geometry_msgs/msg/TwistStamped"]
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]
    G = {k: ts.types["geometry_msgs/msg/" + k] for k in
         ["Pose", "Point", "Quaternion", "PoseWithCovariance", "Twist", "TwistWithCovariance", "Vector3"]}
    poses, refs, cmds = flight(seconds)
    cams = [k / camera_hz for k in range(int(seconds * camera_hz))] if camera_bytes else []
    # Odometry carries a body-frame twist (REP 105): the true velocity of the pose path.
    w = Writer(out, version=8, storage_plugin=plugin or StoragePlugin.MCAP)
    if mode:
        w.set_compression(*mode)
    with w:
        co = w.add_connection("/drone/odom", "nav_msgs/msg/Odometry", typestore=ts)
        cr = w.add_connection("/drone/reference", "geometry_msgs/msg/PoseStamped", typestore=ts)
        cc = w.add_connection("/drone/cmd", "geometry_msgs/msg/TwistStamped", typestore=ts)
        # A rig of `cameras` cameras triggered together: /camera/image/compressed, then
        # /camera2/..., each frame at the same time.
        cis = [w.add_connection("/camera%s/image/compressed" % ("" if k == 0 else k + 1),
                                "sensor_msgs/msg/CompressedImage", typestore=ts)
               for k in range(cameras if cams else 0)]
        events = [(x[0], 0, x) for x in poses] + [(x[0], 1, x) for x in refs] + [(x[0], 2, x) for x in cmds]
        events += [(t, 3, k) for t in cams for k in range(len(cis))]
        events.sort(key=lambda e: (e[0], e[1]))
        for t, kind, x in events:
            n = ns(t)
            hdr = Header(stamp=Time(sec=n // 10**9, nanosec=n % 10**9), frame_id="world")
            if kind == 3:
                m = ts.types["sensor_msgs/msg/CompressedImage"](
                    header=hdr, format="jpeg", data=np.frombuffer(os.urandom(camera_bytes), dtype=np.uint8))
                w.write(cis[x], n, ts.serialize_cdr(m, "sensor_msgs/msg/CompressedImage"))
            elif kind == 0:
                vb = flight_velocity(t, x[2], body=True)
                qx, qy, qz, qw = x[2]
                pose = G["Pose"](position=G["Point"](x=x[1][0], y=x[1][1], z=x[1][2]),
                                 orientation=G["Quaternion"](x=qx, y=qy, z=qz, w=qw))
                tw = G["Twist"](linear=G["Vector3"](x=vb[0], y=vb[1], z=vb[2]),
                                angular=G["Vector3"](x=0.0, y=0.0, z=0.0))
                m = Odometry(header=hdr, child_frame_id="base_link",
                             pose=G["PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
                             twist=G["TwistWithCovariance"](twist=tw, covariance=np.zeros(36)))
                w.write(co, n, ts.serialize_cdr(m, "nav_msgs/msg/Odometry"))
            elif kind == 1:
                pose = G["Pose"](position=G["Point"](x=x[1][0], y=x[1][1], z=x[1][2]),
                                 orientation=G["Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0))
                w.write(cr, n, ts.serialize_cdr(PoseStamped(header=hdr, pose=pose), "geometry_msgs/msg/PoseStamped"))
            else:
                tw = G["Twist"](linear=G["Vector3"](x=x[1][0], y=x[1][1], z=x[1][2]),
                                angular=G["Vector3"](x=0.0, y=0.0, z=0.0))
                w.write(cc, n, ts.serialize_cdr(TwistStamped(header=hdr, twist=tw), "geometry_msgs/msg/TwistStamped"))


def write_rosbag2(out, storage, compression="none", poses_only=False):
    """rosbags' rosbag2 writer: the rosbags flight in sqlite3 or MCAP storage, compressed."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
    plugin = {"sqlite3": StoragePlugin.SQLITE3, "mcap": StoragePlugin.MCAP}[storage]
    mode = {"none": None, "file": CompressionMode.FILE, "message": CompressionMode.MESSAGE}[compression]
    write_rosbags(out, plugin=plugin, mode=mode and (mode, CompressionFormat.ZSTD))


def write_bag1(out, compression="none", seconds=30.0, camera_bytes=2000, camera_hz=30.0):
    """rosbags' ROS 1 bag writer with the paper's topic names and a camera."""
    import os
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS1_NOETIC)
    T = {k: ts.types[k] for k in ["geometry_msgs/msg/TransformStamped", "geometry_msgs/msg/Transform",
                                  "geometry_msgs/msg/Vector3", "geometry_msgs/msg/Quaternion",
                                  "geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/Pose",
                                  "geometry_msgs/msg/Point", "geometry_msgs/msg/Twist",
                                  "nav_msgs/msg/Odometry", "geometry_msgs/msg/PoseWithCovariance",
                                  "geometry_msgs/msg/TwistWithCovariance", "std_msgs/msg/Header",
                                  "builtin_interfaces/msg/Time", "sensor_msgs/msg/CompressedImage"]}
    g = lambda n: T[n if "/" in n else "geometry_msgs/msg/" + n]
    poses, refs, cmds = flight(seconds)
    cams = [k / camera_hz for k in range(int(seconds * camera_hz))] if camera_bytes else []
    w = Writer(out)
    if compression != "none":
        w.set_compression({"bz2": Writer.CompressionFormat.BZ2, "lz4": Writer.CompressionFormat.LZ4}[compression])
    with w:
        cv = w.add_connection("/vicon/bebop/bebop", "geometry_msgs/msg/TransformStamped", typestore=ts)
        co = w.add_connection("/bebop/odom", "nav_msgs/msg/Odometry", typestore=ts)
        cr = w.add_connection("/bebop/reference", "geometry_msgs/msg/PoseStamped", typestore=ts)
        cc = w.add_connection("/bebop/cmd_vel", "geometry_msgs/msg/Twist", typestore=ts)
        ci = w.add_connection("/bebop/image_raw/compressed", "sensor_msgs/msg/CompressedImage", typestore=ts)
        events = ([(x[0], 0, x) for x in poses] + [(x[0], 1, x) for x in refs] + [(x[0], 2, x) for x in cmds]
                  + [(t, 3, None) for t in cams] + [(x[0], 4, x) for x in refs[::3]])
        events.sort(key=lambda e: (e[0], e[1]))
        for seq, (t, kind, x) in enumerate(events):
            n = ns(t)
            hdr = T["std_msgs/msg/Header"](seq=seq, stamp=T["builtin_interfaces/msg/Time"](sec=n // 10**9, nanosec=n % 10**9), frame_id="world")
            if kind == 0:
                qx, qy, qz, qw = x[2]
                m = g("TransformStamped")(header=hdr, child_frame_id="bebop", transform=g("Transform")(
                    translation=g("Vector3")(x=x[1][0], y=x[1][1], z=x[1][2]),
                    rotation=g("Quaternion")(x=qx, y=qy, z=qz, w=qw)))
                w.write(cv, n, ts.serialize_ros1(m, "geometry_msgs/msg/TransformStamped"))
            elif kind == 1:
                m = g("PoseStamped")(header=hdr, pose=g("Pose")(position=g("Point")(x=x[1][0], y=x[1][1], z=x[1][2]),
                                                             orientation=g("Quaternion")(x=0.0, y=0.0, z=0.0, w=1.0)))
                w.write(cr, n, ts.serialize_ros1(m, "geometry_msgs/msg/PoseStamped"))
            elif kind == 2:
                m = g("Twist")(linear=g("Vector3")(x=x[1][0], y=x[1][1], z=x[1][2]),
                               angular=g("Vector3")(x=0.0, y=0.0, z=0.0))
                w.write(cc, n, ts.serialize_ros1(m, "geometry_msgs/msg/Twist"))
            elif kind == 3:
                m = T["sensor_msgs/msg/CompressedImage"](header=hdr, format="jpeg",
                                                         data=np.frombuffer(os.urandom(camera_bytes), dtype=np.uint8))
                w.write(ci, n, ts.serialize_ros1(m, "sensor_msgs/msg/CompressedImage"))
            else:
                # The Bebop's own odometry (drifting, 33 Hz): not the measurement.
                pose = g("Pose")(position=g("Point")(x=x[1][0] + 0.3, y=x[1][1], z=x[1][2]),
                                 orientation=g("Quaternion")(x=0.0, y=0.0, z=0.0, w=1.0))
                tw = g("Twist")(linear=g("Vector3")(x=0.0, y=0.0, z=0.0), angular=g("Vector3")(x=0.0, y=0.0, z=0.0))
                m = T["nav_msgs/msg/Odometry"](header=hdr, child_frame_id="base_link",
                                               pose=g("PoseWithCovariance")(pose=pose, covariance=np.zeros(36)),
                                               twist=g("TwistWithCovariance")(twist=tw, covariance=np.zeros(36)))
                w.write(co, n, ts.serialize_ros1(m, "nav_msgs/msg/Odometry"))


# `nan`: the pose messages (by time, s) given a non-finite value, and in which field; then the
# commands'. 12.0 to 12.0042 s is two consecutive pose messages.
NAN_POSES = [((5.0, 5.0), "position.x"), ((7.0, 7.0), "orientation.z"),
             ((12.0, 12.0042), "twist.linear.y")]
NAN_COMMANDS = [(15.002, "linear.x", math.nan), (20.502, "linear.z", math.inf)]


def nan_pose_field(t):
    """The pose field `nan` makes non-finite at time t, or None."""
    for (a, b), f in NAN_POSES:
        if a - 1e-9 <= t <= b + 1e-9:
            return f
    return None


def write_frames(out, fmt, child=None, tf=False, late=False, bad=False, nan=None, tfref=False):
    """rosbags' serializers: the flight's pose as Odometry with a chosen child_frame_id, or as
    child frames of /tf, in a ROS 1 bag, a rosbag2 sqlite3 folder or a ROS 1 MCAP. `nan`:
    "few" puts non-finite values in the messages NAN_POSES and NAN_COMMANDS name, "cmds"
    makes every command's linear.x NaN."""
    from rosbags.typesys import Stores, get_typestore, get_types_from_msg
    ros1 = fmt in ("bag1", "ros1mcap")
    ts = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    if "tf2_msgs/msg/TFMessage" not in ts.types:
        ts.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage"))
    T = lambda n: ts.types[n if "/" in n else "geometry_msgs/msg/" + n]
    ser = ts.serialize_ros1 if ros1 else ts.serialize_cdr
    poses, refs, cmds = flight()
    topics = {"/odom": "nav_msgs/msg/Odometry", "/reference": "geometry_msgs/msg/PoseStamped",
              "/cmd_vel": "geometry_msgs/msg/Twist"}
    if tf:
        del topics["/odom"]
        topics["/tf"] = "tf2_msgs/msg/TFMessage"
    if tfref:
        del topics["/reference"]
    if fmt == "bag1":
        from rosbags.rosbag1 import Writer
        w = Writer(out)
        w.open()
        conns = {t: w.add_connection(t, ty, typestore=ts) for t, ty in topics.items()}
        write = lambda topic, n, data: w.write(conns[topic], n, data)
    elif fmt == "db3":
        from rosbags.rosbag2 import StoragePlugin, Writer
        w = Writer(out, version=8, storage_plugin=StoragePlugin.SQLITE3)
        w.open()
        conns = {t: w.add_connection(t, ty, typestore=ts) for t, ty in topics.items()}
        write = lambda topic, n, data: w.write(conns[topic], n, data)
    elif fmt == "json":
        # JSON channels (jsonschema schemas named by the ROS type), as a ROS bridge writes
        # them; an empty child_frame_id is left out, as JSON writers drop empty fields.
        import dataclasses
        from mcap.writer import Writer
        f = open(out, "wb")
        w = Writer(f)
        w.start(profile="", library="make_logs.py (json)")
        conns = {t: w.register_channel(t, "json", w.register_schema(ty.replace("/msg/", "/"), "jsonschema", b"{}"))
                 for t, ty in topics.items()}

        def plain(x):
            if dataclasses.is_dataclass(x):
                return {k.name: plain(getattr(x, k.name)) for k in dataclasses.fields(x)
                        if not (k.name == "child_frame_id" and getattr(x, k.name) == "")}
            if isinstance(x, np.ndarray):
                return x.tolist()
            if isinstance(x, float) and not math.isfinite(x):
                return None  # JSON has no NaN: writers emit null
            if isinstance(x, list):
                return [plain(y) for y in x]
            return x
        ser = lambda m, ty: json.dumps(plain(m)).encode()
        write = lambda topic, n, data: w.add_message(conns[topic], log_time=n, data=bytes(data), publish_time=n)
    else:
        from mcap.writer import Writer
        f = open(out, "wb")
        w = Writer(f)
        w.start(profile="ros1", library="make_logs.py (rosbags serialization)")
        conns = {}
        for t, ty in topics.items():
            name = ty.replace("/msg/", "/")
            sid = w.register_schema(name, "ros1msg", ts.generate_msgdef(ty)[0].encode())
            conns[t] = w.register_channel(t, "ros1", sid)
        write = lambda topic, n, data: w.add_message(conns[topic], log_time=n, data=bytes(data), publish_time=n)
    hdr = lambda t, frame, seq: (T("std_msgs/msg/Header")(seq=seq, stamp=T("builtin_interfaces/msg/Time")(
        sec=ns(t) // 10**9, nanosec=ns(t) % 10**9), frame_id=frame) if ros1 else T("std_msgs/msg/Header")(
        stamp=T("builtin_interfaces/msg/Time")(sec=ns(t) // 10**9, nanosec=ns(t) % 10**9), frame_id=frame))
    vec = lambda v: T("Vector3")(x=float(v[0]), y=float(v[1]), z=float(v[2]))
    quat = lambda q: T("Quaternion")(x=q[0], y=q[1], z=q[2], w=q[3])
    zero = np.zeros(36)

    def tfs(t, child, p, q, seq):
        return T("TransformStamped")(header=hdr(t, "world", seq), child_frame_id=child,
                                     transform=T("Transform")(translation=vec(p), rotation=quat(q)))

    events = [(x[0], 0, x) for x in poses] + [(x[0], 1, x) for x in refs] + [(x[0], 2, x) for x in cmds]
    if tf:
        events += [(k / 30.0 + 0.001, 3, None) for k in range(int(poses[-1][0] * 30))]
    if late:
        events += [(20.001 + 0.001 * i, 0, x) for i, x in enumerate(p for p in poses if 18.0 <= p[0] < 18.0125)]
    events.sort(key=lambda e: (e[0], e[1]))
    for seq, (t, kind, x) in enumerate(events):
        if kind == 0:
            t = x[0]  # a late message keeps its own time
        n = ns(t)
        if kind == 0 and tf and bad and 15.0 <= t < 15.004:
            import struct
            head = b"" if ros1 else b"\x00\x01\x00\x00"
            write("/tf", n, head + struct.pack("<I", 0xFFFFFFFF) + b"\x00" * 6)
        elif kind == 0 and tf:
            q = x[2]
            p = x[1]
            if nan and abs(t - 5.0) < 1e-9:
                p = (math.nan, p[1], p[2])
            m = T("tf2_msgs/msg/TFMessage")(transforms=[
                tfs(t, "camera", (0.1, 0.0, -0.05), (0.0, 0.0, 0.0, 1.0), seq),
                tfs(t, "quad", p, q, seq),
                tfs(t, "marker", x[1], (0.0, 0.0, 0.0, 0.0), seq)])
            write("/tf", n, ser(m, "tf2_msgs/msg/TFMessage"))
        elif kind == 3:
            m = T("tf2_msgs/msg/TFMessage")(transforms=[tfs(t, "odom", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), seq)])
            write("/tf", n, ser(m, "tf2_msgs/msg/TFMessage"))
        elif kind == 0:
            v = flight_velocity(t, x[2], body=child not in ("", "world"))
            p, q = list(x[1]), list(x[2])
            bad_field = nan_pose_field(t) if nan == "few" else None
            if bad_field == "position.x":
                p[0] = math.nan
            elif bad_field == "orientation.z":
                q[2] = math.nan
            elif bad_field == "twist.linear.y":
                v = [v[0], math.nan, v[2]]
            pose = T("Pose")(position=T("Point")(x=p[0], y=p[1], z=p[2]), orientation=quat(q))
            tw = T("Twist")(linear=vec(v), angular=vec((0, 0, 0)))
            m = T("nav_msgs/msg/Odometry")(header=hdr(t, "world", seq), child_frame_id=child,
                                           pose=T("PoseWithCovariance")(pose=pose, covariance=zero),
                                           twist=T("TwistWithCovariance")(twist=tw, covariance=zero))
            write("/odom", n, ser(m, "nav_msgs/msg/Odometry"))
        elif kind == 1 and tfref:
            m = T("tf2_msgs/msg/TFMessage")(transforms=[tfs(t, "target", x[1], (0.0, 0.0, 0.0, 1.0), seq)])
            write("/tf", n, ser(m, "tf2_msgs/msg/TFMessage"))
        elif kind == 1:
            m = T("PoseStamped")(header=hdr(t, "world", seq), pose=T("Pose")(
                position=T("Point")(x=x[1][0], y=x[1][1], z=x[1][2]), orientation=quat((0.0, 0.0, 0.0, 1.0))))
            write("/reference", n, ser(m, "geometry_msgs/msg/PoseStamped"))
        else:
            u = list(x[1])
            if nan == "cmds":
                u[0] = math.nan
            for tc, field, val in (NAN_COMMANDS if nan == "few" else []):
                if abs(t - tc) < 1e-9:
                    u["xyz".index(field[-1])] = val
            m = T("Twist")(linear=vec(u), angular=vec((0, 0, 0)))
            write("/cmd_vel", n, ser(m, "geometry_msgs/msg/Twist"))
    if fmt in ("ros1mcap", "json"):
        w.finish()
        f.close()
    else:
        w.close()


def write_json(out):
    from mcap.writer import Writer
    poses, refs, cmds = flight()
    schema = json.dumps({"type": "object", "properties": {
        "timestamp": {"type": "object"}, "pose": {"type": "object"}}}).encode()
    cmd_schema = json.dumps({"type": "object", "properties": {
        "t": {"type": "number"}, "pitch": {"type": "number"}, "roll": {"type": "number"},
        "climb": {"type": "number"}}}).encode()
    with open(out, "wb") as f:
        w = Writer(f)
        w.start(profile="", library="make_logs.py")
        s1 = w.register_schema("foxglove.PoseInFrame", "jsonschema", schema)
        s2 = w.register_schema("my.Command", "jsonschema", cmd_schema)
        c_pose = w.register_channel("/mocap/pose", "json", s1)
        c_ref = w.register_channel("/plan/pose", "json", s1)
        c_cmd = w.register_channel("/ctrl", "json", s2)
        events = [(x[0], 0, x) for x in poses] + [(x[0], 1, x) for x in refs] + [(x[0], 2, x) for x in cmds]
        events.sort(key=lambda e: (e[0], e[1]))
        for t, kind, x in events:
            n = ns(t)
            if kind < 2:
                q = x[2] if kind == 0 else (0.0, 0.0, 0.0, 1.0)
                d = {"timestamp": {"sec": n // 10**9, "nsec": n % 10**9}, "frame_id": "world",
                     "pose": {"position": dict(zip("xyz", x[1])), "orientation": dict(zip("xyzw", q))}}
                ch = c_pose if kind == 0 else c_ref
            else:
                d = {"t": T0 + t, "pitch": x[1][0], "roll": x[1][1], "climb": x[1][2]}
                ch = c_cmd
            w.add_message(ch, log_time=n, data=json.dumps(d).encode(), publish_time=n)
        w.finish()


if __name__ == "__main__":
    kind, out = sys.argv[1], sys.argv[2]
    if kind == "ros2":
        write_ros2(out)
    elif kind in ("lz4", "none"):
        write_ros2(out, kind)
    elif kind == "transform":
        write_ros2(out, transform=True)
    elif kind == "ros1":
        write_ros1(out)
    elif kind == "rosbags":
        write_rosbags(out)
    elif kind == "json":
        write_json(out)
    elif kind.startswith("odom-"):
        rest = sys.argv[4:]
        nan = "few" if "nan" in rest else "cmds" if "nancmd" in rest else None
        write_frames(out, kind[5:], child="" if sys.argv[3] == "-" else sys.argv[3], late="late" in rest, nan=nan)
    elif kind.startswith("tf-"):
        write_frames(out, kind[3:], tf=True, bad="bad" in sys.argv[3:], nan="nan" in sys.argv[3:],
                     tfref="tfref" in sys.argv[3:])
    elif kind == "bag1":
        a = sys.argv[3:]
        write_bag1(out, a[0] if a else "none", *(float(x) if i == 0 else int(x) for i, x in enumerate(a[1:3])))
    elif kind in ("db3", "db3-humble", "mcap2"):
        write_rosbag2(out, "mcap" if kind == "mcap2" else "sqlite3", *sys.argv[3:4])
        if kind == "db3-humble":
            import glob
            import sqlite3
            db = sqlite3.connect(glob.glob(out + "/*.db3")[0])
            db.execute("DELETE FROM message_definitions")
            db.commit()
            db.close()
    else:
        sys.exit(f"unknown kind {kind}")
