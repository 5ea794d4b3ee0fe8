#!/usr/bin/env python3
"""Writes the committed reader fixtures of crates/dnnctl-logs/tests/data/ with third-party
writers (not dnnctl), then reads each back with a third-party reader and records what that
reader sees in expected.json, so that the Rust tests (tests/fixtures.rs) compare dnnctl's
readers against an independent one without running Python.

Run once, from anywhere, with the interop environment (tests/python/requirements.txt):

  /path/to/.venv/bin/python crates/dnnctl-logs/tests/data/make_fixtures.py

Writers and readers, at the versions pinned in tests/python/requirements.txt:
  mcap==1.6.0, mcap-ros2-support==0.6.0, mcap-ros1-support==0.9.0 (Foxglove's MCAP writer
  and readers), rosbags==0.11.9 (ROS 1 bag and rosbag2 writer and readers), pyulog==1.3.0
  (the ULog reader that checks tests/python/make_ulog.py's file), and Python's csv module.

The flight is 1 s of a circle with a turning yaw: a pose at 50 Hz, odometry and commands at
10 Hz, stamped from the wall-clock epoch T0. Every file is rewritten from scratch; the output
is the same on every run (no random bytes, no clock).
"""
import csv
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[3]
T0 = 1_700_000_000
POSE_HZ, CONTROL_HZ, SECONDS = 25, 5, 1.0

SEP = "=" * 80 + "\n"
R2 = {
    "builtin_interfaces/Time": "int32 sec\nuint32 nanosec\n",
    "std_msgs/Header": "builtin_interfaces/Time stamp\nstring frame_id\n",
    "geometry_msgs/Point": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/Quaternion": "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
    "geometry_msgs/Pose": "Point position\nQuaternion orientation\n",
    "geometry_msgs/Vector3": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/Twist": "Vector3 linear\nVector3 angular\n",
    "geometry_msgs/PoseWithCovariance": "Pose pose\nfloat64[36] covariance\n",
    "geometry_msgs/TwistWithCovariance": "Twist twist\nfloat64[36] covariance\n",
}
R1 = dict(R2)
R1["std_msgs/Header"] = "uint32 seq\ntime stamp\nstring frame_id\n"
R1["geometry_msgs/Quaternion"] = "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n"
del R1["builtin_interfaces/Time"]

# The key fields recorded per type (dotted paths, numbers; a stamp in seconds) and the string
# fields.
FIELDS = {
    "geometry_msgs/PoseStamped": ["header.stamp", "pose.position.x", "pose.position.y",
                                  "pose.position.z", "pose.orientation.z", "pose.orientation.w"],
    "nav_msgs/Odometry": ["header.stamp", "pose.pose.position.x", "pose.pose.position.z",
                          "pose.pose.orientation.w", "twist.twist.linear.x",
                          "twist.twist.angular.z"],
    "geometry_msgs/Twist": ["linear.x", "linear.y", "linear.z", "angular.z"],
    "geometry_msgs/TransformStamped": ["header.stamp", "transform.translation.x",
                                       "transform.translation.z", "transform.rotation.z",
                                       "transform.rotation.w"],
}
STRINGS = {
    "geometry_msgs/PoseStamped": ["header.frame_id"],
    "nav_msgs/Odometry": ["header.frame_id", "child_frame_id"],
    "geometry_msgs/Twist": [],
    "geometry_msgs/TransformStamped": ["header.frame_id", "child_frame_id"],
}


def msgdef(defs, main, deps):
    return main + "".join(SEP + "MSG: " + d + "\n" + defs[d] for d in deps)


def r2_defs():
    return {
        "geometry_msgs/msg/PoseStamped": msgdef(
            R2, "std_msgs/Header header\nPose pose\n",
            ["std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/Pose",
             "geometry_msgs/Point", "geometry_msgs/Quaternion"]),
        "nav_msgs/msg/Odometry": msgdef(
            R2, "std_msgs/Header header\nstring child_frame_id\n"
                "geometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist\n",
            ["std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/PoseWithCovariance",
             "geometry_msgs/Pose", "geometry_msgs/Point", "geometry_msgs/Quaternion",
             "geometry_msgs/TwistWithCovariance", "geometry_msgs/Twist", "geometry_msgs/Vector3"]),
        "geometry_msgs/msg/Twist": msgdef(R2, R2["geometry_msgs/Twist"], ["geometry_msgs/Vector3"]),
    }


def pose_at(t):
    yaw = 0.4 * t
    return ((math.cos(t), math.sin(t), 1.0 + 0.1 * t), (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)))


def events():
    """(t, kind, k) in time order: kind 0 pose, 1 odometry, 2 command."""
    ev = [(i / POSE_HZ, 0, i) for i in range(int(SECONDS * POSE_HZ))]
    ev += [(k / CONTROL_HZ + 0.001, 1, k) for k in range(int(SECONDS * CONTROL_HZ))]
    ev += [(k / CONTROL_HZ + 0.002, 2, k) for k in range(int(SECONDS * CONTROL_HZ))]
    return sorted(ev)


def command(k):
    return (0.05 * k, -0.02 * k, 0.1 - 0.01 * k, 0.4)


def ns(t):
    return int(round((T0 + t) * 1e9))


def plain_msg(kind, t, k, ros1):
    """The flight's message as nested dicts (the mcap-ros2 writer's input)."""
    n = ns(t)
    stamp = {"sec": n // 10**9, "nanosec": n % 10**9}
    hdr = {"stamp": stamp, "frame_id": "world"}
    p, q = pose_at(t)
    pose = {"position": dict(zip("xyz", p)), "orientation": dict(zip("xyzw", q))}
    if kind == 0:
        return {"header": hdr, "pose": pose}
    if kind == 1:
        tw = {"linear": {"x": -math.sin(t), "y": math.cos(t), "z": 0.1},
              "angular": {"x": 0.0, "y": 0.0, "z": 0.4}}
        return {"header": hdr, "child_frame_id": "base_link",
                "pose": {"pose": pose, "covariance": [0.0] * 36},
                "twist": {"twist": tw, "covariance": [0.0] * 36}}
    c = command(k)
    return {"linear": dict(zip("xyz", c[:3])), "angular": {"x": 0.0, "y": 0.0, "z": c[3]}}


TOPICS = {0: ("/pose", "geometry_msgs/msg/PoseStamped"), 1: ("/odom", "nav_msgs/msg/Odometry"),
          2: ("/cmd_vel", "geometry_msgs/msg/Twist")}


# ---------------------------------------------------------------- writers


def write_mcap_ros2(out):
    from mcap.writer import CompressionType
    from mcap_ros2.writer import Writer
    with open(out, "wb") as f:
        w = Writer(f, chunk_size=2048, compression=CompressionType.ZSTD)
        defs = r2_defs()
        schemas = {kind: w.register_msgdef(ty, defs[ty]) for kind, (_, ty) in TOPICS.items()}
        for t, kind, k in events():
            w.write_message(TOPICS[kind][0], schemas[kind], plain_msg(kind, t, k, False),
                            log_time=ns(t) + 1000, publish_time=ns(t))
        w.finish()


def write_mcap_ros1(out):
    from mcap_ros1._vendor.genpy.dynamic import generate_dynamic
    from mcap_ros1._vendor.genpy.rostime import Time
    from mcap_ros1.writer import Writer
    ps_def = msgdef(R1, "Header header\nPose pose\n",
                    ["std_msgs/Header", "geometry_msgs/Pose", "geometry_msgs/Point",
                     "geometry_msgs/Quaternion"])
    PS = generate_dynamic("geometry_msgs/PoseStamped", ps_def)["geometry_msgs/PoseStamped"]
    tw_def = msgdef(R1, R1["geometry_msgs/Twist"], ["geometry_msgs/Vector3"])
    TW = generate_dynamic("geometry_msgs/Twist", tw_def)["geometry_msgs/Twist"]
    with open(out, "wb") as f:
        w = Writer(f, chunk_size=2048)
        for seq, (t, kind, k) in enumerate(e for e in events() if e[1] != 1):
            if kind == 0:
                m = PS()
                n = ns(t)
                m.header.seq = seq
                m.header.stamp = Time(n // 10**9, n % 10**9)
                m.header.frame_id = "world"
                p, q = pose_at(t)
                m.pose.position.x, m.pose.position.y, m.pose.position.z = p
                (m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z,
                 m.pose.orientation.w) = q
                w.write_message("/pose", m, log_time=ns(t), publish_time=ns(t))
            else:
                m = TW()
                c = command(k)
                m.linear.x, m.linear.y, m.linear.z = c[:3]
                m.angular.z = c[3]
                w.write_message("/cmd_vel", m, log_time=ns(t), publish_time=ns(t))
        w.finish()


def write_truncated(src, out):
    """The ROS 2 MCAP cut in the middle of a chunk past its middle: no summary, no footer."""
    b = Path(src).read_bytes()
    # The chunks (opcode 0x06) found from the top-level records' lengths.
    offsets, pos = [], 8
    while pos + 9 <= len(b):
        op, length = b[pos], int.from_bytes(b[pos + 1:pos + 9], "little")
        if op == 0x06:
            offsets.append((pos, length))
        if op == 0x02:
            break
        pos += 9 + length
    at, length = offsets[len(offsets) // 2]
    Path(out).write_bytes(b[:at + 9 + length // 2])


def ros1_store():
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS1_NOETIC)


def ros2_store():
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_HUMBLE)


def rosbags_msg(ts, kind, t, k, transform=False):
    """The flight's message as rosbags' typestore types."""
    import numpy as np
    T = lambda n: ts.types[n if "/" in n else "geometry_msgs/msg/" + n]
    n = ns(t)
    time = T("builtin_interfaces/msg/Time")(sec=n // 10**9, nanosec=n % 10**9)
    if "seq" in T("std_msgs/msg/Header").__dataclass_fields__:
        hdr = T("std_msgs/msg/Header")(seq=k, stamp=time, frame_id="world")
    else:
        hdr = T("std_msgs/msg/Header")(stamp=time, frame_id="world")
    p, q = pose_at(t)
    point, quat = T("Point")(x=p[0], y=p[1], z=p[2]), T("Quaternion")(x=q[0], y=q[1], z=q[2], w=q[3])
    v3 = lambda x, y, z: T("Vector3")(x=x, y=y, z=z)
    if kind == 0 and transform:
        return T("TransformStamped")(header=hdr, child_frame_id="quad", transform=T("Transform")(
            translation=v3(*p), rotation=quat))
    if kind == 0:
        return T("PoseStamped")(header=hdr, pose=T("Pose")(position=point, orientation=quat))
    if kind == 1:
        tw = T("Twist")(linear=v3(-math.sin(t), math.cos(t), 0.1), angular=v3(0.0, 0.0, 0.4))
        return T("nav_msgs/msg/Odometry")(
            header=hdr, child_frame_id="base_link",
            pose=T("PoseWithCovariance")(pose=T("Pose")(position=point, orientation=quat),
                                         covariance=np.zeros(36)),
            twist=T("TwistWithCovariance")(twist=tw, covariance=np.zeros(36)))
    c = command(k)
    return T("Twist")(linear=v3(*c[:3]), angular=v3(0.0, 0.0, c[3]))


def write_bag1(out, compression):
    from rosbags.rosbag1 import Writer
    ts = ros1_store()
    w = Writer(Path(out))
    w.set_compression({"bz2": Writer.CompressionFormat.BZ2, "lz4": Writer.CompressionFormat.LZ4}[compression])
    w.chunk_threshold = 4096
    types = {0: ("/vicon/quad", "geometry_msgs/msg/TransformStamped"), 1: TOPICS[1], 2: TOPICS[2]}
    with w:
        conns = {kind: w.add_connection(topic, ty, typestore=ts) for kind, (topic, ty) in types.items()}
        for t, kind, k in events():
            m = rosbags_msg(ts, kind, t, k, transform=True)
            w.write(conns[kind], ns(t), ts.serialize_ros1(m, types[kind][1]))


def write_rosbag2(out, storage):
    from rosbags.rosbag2 import StoragePlugin, Writer
    ts = ros2_store()
    plugin = {"sqlite3": StoragePlugin.SQLITE3, "mcap": StoragePlugin.MCAP}[storage]
    with Writer(Path(out), version=8, storage_plugin=plugin) as w:
        conns = {kind: w.add_connection(topic, ty, typestore=ts) for kind, (topic, ty) in TOPICS.items()}
        for t, kind, k in events():
            w.write(conns[kind], ns(t), ts.serialize_cdr(rosbags_msg(ts, kind, t, k), TOPICS[kind][1]))


def write_ulog(out):
    subprocess.run([sys.executable, str(REPO / "tests/python/make_ulog.py"), str(out),
                    "--seconds", "0.2", "--attitude"], check=True)


def write_csv(out):
    """Python's csv module: the header and every third row fully quoted, CRLF line ends, a
    bool column as pyulog's ulog2csv writes it, one empty cell."""
    with open(out, "w", newline="") as f:
        quoted = csv.writer(f, quoting=csv.QUOTE_ALL)
        plain = csv.writer(f)
        quoted.writerow(["timestamp", "x", "y", "z", "armed"])
        for i in range(12):
            t = i / POSE_HZ
            p, _ = pose_at(t)
            row = [5_000_000 + 20_000 * i, repr(p[0]), repr(p[1]), "" if i == 4 else repr(p[2]),
                   "True" if i >= 2 else "False"]
            (quoted if i % 3 == 0 else plain).writerow(row)


# ---------------------------------------------------------------- what the readers see


def get(msg, path):
    v = msg
    for part in path.split("."):
        v = getattr(v, part)
    if hasattr(v, "nanosec"):
        return v.sec + v.nanosec * 1e-9
    if hasattr(v, "nsecs"):
        return v.secs + v.nsecs * 1e-9
    return float(v)


def normalize(ty):
    parts = ty.split("/")
    return parts[0] + "/" + parts[-1]


def summarize(messages):
    """messages: (topic, type, log_time_ns, decoded) in file order -> per-topic summary."""
    topics = {}
    for topic, ty, log_time, msg in messages:
        ty = normalize(ty)
        entry = topics.setdefault(topic, {"type": ty, "count": 0, "fields": FIELDS[ty],
                                          "strings": STRINGS[ty]})
        row = {"log_time_ns": log_time, "values": [get(msg, p) for p in FIELDS[ty]],
               "strings": [str(getattr_path(msg, p)) for p in STRINGS[ty]]}
        if entry["count"] == 0:
            entry["first"] = row
        entry["last"] = row
        entry["count"] += 1
    return topics


def getattr_path(msg, path):
    for part in path.split("."):
        msg = getattr(msg, part)
    return msg


def read_mcap(path, truncated=False):
    from mcap.reader import NonSeekingReader, make_reader
    from mcap_ros1.decoder import DecoderFactory as Ros1Decoder
    from mcap_ros2.decoder import DecoderFactory as Ros2Decoder
    out, error = [], None
    with open(path, "rb") as f:
        factories = [Ros2Decoder(), Ros1Decoder()]
        r = NonSeekingReader(f, decoder_factories=factories) if truncated else make_reader(f, decoder_factories=factories)
        try:
            for schema, channel, message, decoded in r.iter_decoded_messages(log_time_order=False):
                out.append((channel.topic, schema.name, message.log_time, decoded))
        except Exception as e:  # the truncated file: the complete messages before the cut
            if not truncated:
                raise
            error = type(e).__name__
    return out, error


def read_bag1(path):
    from rosbags.rosbag1 import Reader
    ts = ros1_store()
    with Reader(Path(path)) as r:
        return [(c.topic, c.msgtype, t, ts.deserialize_ros1(raw, c.msgtype)) for c, t, raw in r.messages()]


def read_rosbag2(path):
    from rosbags.rosbag2 import Reader
    ts = ros2_store()
    with Reader(Path(path)) as r:
        return [(c.topic, c.msgtype, t, ts.deserialize_cdr(raw, c.msgtype)) for c, t, raw in r.messages()]


def num(v):
    v = float(v)
    return None if math.isnan(v) else v


def read_ulog(path):
    from pyulog import ULog
    u = ULog(str(path))
    topics = {}
    for d in u.data_list:
        label = d.name if d.multi_id == 0 else "%s:%d" % (d.name, d.multi_id)
        topics[label] = {"rows": len(d.data["timestamp"]),
                         "first": {k: num(v[0]) for k, v in d.data.items()}}
    return {"version": u.file_version if hasattr(u, "file_version") else 1,
            "dropouts": [len(u.dropouts), sum(x.duration for x in u.dropouts)], "topics": topics}


def read_csv_file(path):
    def cell(s):
        if s == "":
            return None
        if s.lower() in ("true", "false"):
            return 1.0 if s.lower() == "true" else 0.0
        return float(s)
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    body = [[cell(c) for c in r] for r in rows[1:]]
    return {"header": rows[0], "rows": len(body), "first": body[0], "last": body[-1],
            "with_empty": next(i for i, r in enumerate(body) if None in r)}


def versions():
    from importlib.metadata import version
    return {p: version(p) for p in ["mcap", "mcap-ros2-support", "mcap-ros1-support", "rosbags", "pyulog"]}


def main():
    for p in HERE.iterdir():
        if p.name not in ("make_fixtures.py", "README.md"):
            shutil.rmtree(p) if p.is_dir() else p.unlink()
    expected = {"writers_and_readers": versions(), "files": {}}
    files = expected["files"]

    write_mcap_ros2(HERE / "ros2.mcap")
    files["ros2.mcap"] = {"reader": "mcap + mcap-ros2-support", "topics": summarize(read_mcap(HERE / "ros2.mcap")[0])}
    write_mcap_ros1(HERE / "ros1.mcap")
    files["ros1.mcap"] = {"reader": "mcap + mcap-ros1-support", "topics": summarize(read_mcap(HERE / "ros1.mcap")[0])}
    write_truncated(HERE / "ros2.mcap", HERE / "truncated.mcap")
    msgs, error = read_mcap(HERE / "truncated.mcap", truncated=True)
    files["truncated.mcap"] = {"reader": "mcap NonSeekingReader (until %s)" % error, "topics": summarize(msgs)}
    for comp in ["bz2", "lz4"]:
        name = "ros1_%s.bag" % comp
        write_bag1(HERE / name, comp)
        files[name] = {"reader": "rosbags.rosbag1", "topics": summarize(read_bag1(HERE / name))}
    for storage in ["sqlite3", "mcap"]:
        name = "rosbag2_" + storage
        write_rosbag2(HERE / name, storage)
        files[name] = {"reader": "rosbags.rosbag2", "topics": summarize(read_rosbag2(HERE / name))}
    write_ulog(HERE / "px4.ulg")
    files["px4.ulg"] = {"reader": "pyulog", **read_ulog(HERE / "px4.ulg")}
    write_csv(HERE / "table.csv")
    files["table.csv"] = {"reader": "Python csv", **read_csv_file(HERE / "table.csv")}
    with open(HERE / "expected.json", "w") as f:
        json.dump(expected, f, indent=1, sort_keys=True)
        f.write("\n")
    total = sum(p.stat().st_size for p in HERE.rglob("*") if p.is_file())
    print("fixtures written: %d bytes in %s" % (total, HERE))


if __name__ == "__main__":
    main()
