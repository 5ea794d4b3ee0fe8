#!/usr/bin/env python3
"""An independent computation of the dataset `dnnctl ingest` should produce from one log,
from the messages as Python's own readers decode them (mcap + mcap-ros2-support /
mcap-ros1-support, rosbags for a ROS 1 bag or a rosbag2 folder of any storage and compression,
json for JSON channels), with numpy; then a
comparison with the Parquet file dnnctl wrote (read with polars).

Usage: expected_dataset.py LOG DATASET.parquet --pose T --reference T --command T
         [--time header|log_time] [--n N] [--gap 4] [--half-window 2.5] [--child-frame F]
         [--reference-child-frame F]
Prints JSON: {"rows": ..., "expected_rows": ..., "max_abs_diff": {col: ...}, "same_axis",
"same_segment", "control_sign": {...}}.

The definitions (what ingest documents): positions interpolated linearly onto command
times; velocities from the odometry twist (in child_frame_id: the body frame, rotated to world,
unless it is empty or the header's frame_id) or else the
least-squares slope of the positions within +-2.5 median periods; e = Rz(-yaw)(p_ref - p);
a step is dropped outside a series' span or when its two neighbouring samples are further
apart than 4 median periods (the median is the element n//2 of the sorted positive
differences); a command gap of more than 4 periods starts a new segment; the first two steps
of a segment give no sample; sample i of N is row floor((2i+1) M / (2N)).
Each topic's messages are taken in log-time order (a stable sort: MCAP and bags need not be
in time order). Dropouts: a message with a non-finite value (NaN, infinity; JSON null) in a
field used (the position, quaternion, velocity or command; the header stamp when it is the
clock), or whose time is behind the latest kept on its topic, is left out, and a new segment starts at the
first command step after the latest time kept on its topic before it.
"""
import argparse
import json
import math
import os

import numpy as np
import polars as pl


def yaw_of(q):
    x, y, z, w = q
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def rot(q, v):
    x, y, z, w = q
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    R = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
    return R @ np.asarray(v)


def g(o, k):
    return o[k] if isinstance(o, dict) else getattr(o, k)


def stamp(st):
    if isinstance(st, (int, float)):
        return float(st)
    sec = g(st, "sec") if (isinstance(st, dict) and "sec" in st) or hasattr(st, "sec") else g(st, "secs")
    for k in ("nanosec", "nsec", "nsecs"):
        if (isinstance(st, dict) and k in st) or (not isinstance(st, dict) and hasattr(st, k)):
            return sec + g(st, k) * 1e-9
    raise ValueError(st)


def extract(m, schema):
    """(stamp or None, pos, quat, vel_body or None, cmd or None) of a decoded message."""
    s = schema.split("/")[-1]
    if schema == "foxglove.PoseInFrame":
        p, q = m["pose"]["position"], m["pose"]["orientation"]
        return stamp(m["timestamp"]), [p[c] for c in "xyz"], [q[c] for c in "xyzw"], None, None
    if s in ("PoseStamped",):
        p, q = g(g(m, "pose"), "position"), g(g(m, "pose"), "orientation")
        return stamp(g(g(m, "header"), "stamp")), [g(p, c) for c in "xyz"], [g(q, c) for c in "xyzw"], None, None
    if s == "TransformStamped":
        tr = g(m, "transform")
        p, q = g(tr, "translation"), g(tr, "rotation")
        return stamp(g(g(m, "header"), "stamp")), [g(p, c) for c in "xyz"], [g(q, c) for c in "xyzw"], None, None
    if s == "Odometry":
        pp = g(g(m, "pose"), "pose")
        p, q = g(pp, "position"), g(pp, "orientation")
        lin = [g(g(g(g(m, "twist"), "twist"), "linear"), c) for c in "xyz"]
        q = [g(q, c) for c in "xyzw"]
        # REP 105: the twist is in child_frame_id; empty or the header's frame means the
        # header's (world) frame, else the body frame, rotated to the world.
        # (JSON writers leave an empty child_frame_id out.)
        child = m.get("child_frame_id", "") if isinstance(m, dict) else g(m, "child_frame_id")
        parent = g(g(m, "header"), "frame_id")
        vel = rot(q, lin) if child not in ("", parent) else np.asarray(lin)
        return stamp(g(g(m, "header"), "stamp")), [g(p, c) for c in "xyz"], q, vel, None
    if s == "TransformStamped":
        tr = g(m, "transform")
        p, q = g(tr, "translation"), g(tr, "rotation")
        return stamp(g(g(m, "header"), "stamp")), [g(p, c) for c in "xyz"], [g(q, c) for c in "xyzw"], None, None
    if s == "TwistStamped":
        lin = g(g(g(m, "twist")), "linear") if False else g(g(m, "twist"), "linear")
        return stamp(g(g(m, "header"), "stamp")), None, None, None, [g(lin, c) for c in "xyz"]
    if s == "Twist":
        lin = g(m, "linear")
        return None, None, None, None, [g(lin, c) for c in "xyz"]
    if schema == "my.Command":  # the JSON test's own command type
        return None, None, None, None, [m["pitch"], m["roll"], m["climb"]]
    raise ValueError(schema)


CHILDREN = ()  # --child-frame, --reference-child-frame: the transforms kept from a TFMessage topic


def add(out, topic, t, m, msgtype):
    """Appends the message's (log time, extracted, child frame) rows: one (child None), or a
    TFMessage's transforms of the CHILDREN."""
    if msgtype.split("/")[-1] == "TFMessage":
        for tr in g(m, "transforms"):
            c = g(tr, "child_frame_id")
            if c in CHILDREN:
                out[topic].append((t * 1e-9, extract(tr, "geometry_msgs/TransformStamped"), c))
    else:
        out[topic].append((t * 1e-9, extract(m, msgtype), None))


def read_messages(log, topics):
    """Each topic's (log time, extracted, child frame) rows in log-time order (stable: rows of
    one time keep their file order), as dnnctl reads every container."""
    out = _read_messages(log, topics)
    for rows in out.values():
        rows.sort(key=lambda r: r[0])
    return out


def _read_messages(log, topics):
    out = {t: [] for t in topics}
    if log.endswith(".bag"):
        from rosbags.rosbag1 import Reader
        from rosbags.typesys import Stores, get_typestore
        ts = get_typestore(Stores.ROS1_NOETIC)
        if "tf2_msgs/msg/TFMessage" not in ts.types:  # Noetic's store lacks tf2_msgs
            from rosbags.typesys import get_types_from_msg
            ts.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms",
                                           "tf2_msgs/msg/TFMessage"))
        with Reader(log) as r:
            for conn, t, raw in r.messages():
                if conn.topic in out:
                    m = ts.deserialize_ros1(raw, conn.msgtype)
                    add(out, conn.topic, t, m, conn.msgtype)
        return out
    if os.path.isdir(log):
        from rosbags.rosbag2 import Reader
        from rosbags.typesys import Stores, get_typestore
        ts = get_typestore(Stores.ROS2_HUMBLE)
        with Reader(log) as r:
            for conn, t, raw in r.messages():
                if conn.topic in out:
                    m = ts.deserialize_cdr(raw, conn.msgtype)
                    add(out, conn.topic, t, m, conn.msgtype)
        return out
    from mcap.reader import make_reader
    from mcap_ros1.decoder import DecoderFactory as D1
    from mcap_ros2.decoder import DecoderFactory as D2
    with open(log, "rb") as f:
        r = make_reader(f, decoder_factories=[D2(), D1()])
        for schema, ch, msg in r.iter_messages(log_time_order=False):
            if ch.topic not in out:
                continue
            if ch.message_encoding == "json":
                m = nulls_to_nan(json.loads(msg.data))
            else:
                m = next(iter(r.iter_decoded_messages(topics=[ch.topic], start_time=msg.log_time,
                                                      end_time=msg.log_time + 1, log_time_order=False)))[3] \
                    if False else None
                m = DEC[ch.id](msg.data) if ch.id in DEC else None
                if m is None:
                    for fac in (D2(), D1()):
                        d = fac.decoder_for(ch.message_encoding, schema)
                        if d is not None:
                            DEC[ch.id] = d
                            m = d(msg.data)
                            break
            add(out, ch.topic, msg.log_time, m, schema.name)
    return out


DEC = {}


def nulls_to_nan(x):
    """A JSON document with its nulls (how JSON writers write NaN) as NaN."""
    if isinstance(x, dict):
        return {k: nulls_to_nan(v) for k, v in x.items()}
    if isinstance(x, list):
        return [nulls_to_nan(v) for v in x]
    return math.nan if x is None else x


def finite(x):
    return x is None or all(v is not None and math.isfinite(v) for v in np.ravel(np.asarray(x, dtype=object)))


def series(msgs, use_header, breaks):
    """(times, extracted) of the messages kept; appends to `breaks` the latest kept time
    before each message left out (see the module's doc)."""
    ts, xs = [], []
    for lt, x, _ in msgs:
        t = x[0] if use_header else lt
        ok = all(finite(v) for v in x[1:]) and (not use_header or finite(t))
        if ok and ts and t < ts[-1]:
            ok = False
        if not ok:
            if ts:
                breaks.append(ts[-1])
            continue
        ts.append(t)
        xs.append(x)
    return np.array(ts), xs


def median_period(t):
    d = np.diff(t)
    d = np.sort(d[d > 0])
    return d[len(d) // 2]


def at(ts, pos, yaw, vel, t, period, gap, hw):
    n = len(ts)
    if t < ts[0] or t > ts[-1]:
        return None
    j = int(np.searchsorted(ts, t, side="right")) - 1
    if ts[j] == t or j + 1 == n:
        a, b, w = j, j, 0.0
    else:
        dt = ts[j + 1] - ts[j]
        if dt > gap * period:
            return None
        a, b, w = j, j + 1, (t - ts[j]) / dt
    p = pos[a] + w * (pos[b] - pos[a])
    if yaw is None:
        y = 0.0
    else:
        d = math.remainder(yaw[b] - yaw[a], 2 * math.pi)
        y = yaw[a] + w * d
    if vel is not None:
        v = vel[a] + w * (vel[b] - vel[a])
    else:
        h = hw * period
        mask = (ts >= t - h) & (ts <= t + h)
        tt, pp = ts[mask], pos[mask]
        if len(tt) < 2:
            return None
        tm = tt.mean()
        v = ((tt - tm)[:, None] * (pp - pp.mean(axis=0))).sum(axis=0) / ((tt - tm) ** 2).sum()
    return p, y, v


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("log")
    ap.add_argument("dataset")
    ap.add_argument("--pose", required=True)
    ap.add_argument("--reference", required=True)
    ap.add_argument("--command", required=True)
    ap.add_argument("--time", default="header")
    ap.add_argument("--n", type=int, required=True)
    ap.add_argument("--gap", type=float, default=4.0)
    ap.add_argument("--half-window", type=float, default=2.5)
    ap.add_argument("--child-frame")
    ap.add_argument("--reference-child-frame")
    a = ap.parse_args()
    global CHILDREN
    ref_child = a.reference_child_frame or a.child_frame
    CHILDREN = (a.child_frame, ref_child)
    msgs = read_messages(a.log, [a.pose, a.reference, a.command])
    use_header = a.time == "header"
    roles = {}
    breaks = []
    for name, topic, child in (("pose", a.pose, a.child_frame), ("ref", a.reference, ref_child)):
        t, xs = series([m for m in msgs[topic] if m[2] in (None, child)], use_header, breaks)
        pos = np.array([x[1] for x in xs])
        yaw = np.array([yaw_of(x[2]) for x in xs]) if xs[0][2] is not None else None
        vel = None
        if xs[0][3] is not None:
            vel = np.array([x[3] for x in xs])  # world frame (extract rotates body twists)
        roles[name] = (t, pos, yaw, vel, median_period(t))
    tc, xs = series(msgs[a.command], use_header, breaks)
    u = np.array([x[4] for x in xs])
    print(json.dumps(compare(roles, tc, u, a.n, a.gap, a.half_window, a.dataset, breaks)))


def compare(roles, tc, u, n, gap, half_window, dataset, breaks=()):
    """Resamples the roles onto the command times tc (commands u), picks n samples per axis
    and compares them with the Parquet file: the report as a dict. roles: {"pose", "ref"} ->
    (t, pos, yaw or None, world velocity or None, median period); a segment also ends before
    the first command step after each time in `breaks`."""
    cp = median_period(tc)
    bs, nb = sorted(breaks), 0
    segments, cur, last = [], [], None
    for k, t in enumerate(tc):
        if last is not None and t - last > gap * cp:
            segments.append(cur)
            cur = []
        crossed = False
        while nb < len(bs) and bs[nb] < t:
            crossed |= last is not None and last <= bs[nb]
            nb += 1
        if crossed:
            segments.append(cur)
            cur = []
        last = t
        P = at(*roles["pose"][:4], t, roles["pose"][4], gap, half_window)
        R = at(*roles["ref"][:4], t, roles["ref"][4], gap, half_window)
        if P is None or R is None:
            segments.append(cur)
            cur = []
            continue
        c, s = math.cos(P[1]), math.sin(P[1])
        Rz = np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]])
        cur.append((t, Rz @ (R[0] - P[0]), Rz @ (R[2] - P[2]), u[k]))
    segments.append(cur)
    rows = []
    sid = 0
    for seg in segments:
        if len(seg) <= 2:
            continue
        for k in range(2, len(seg)):
            rows.append((sid, seg[k][0], [seg[k - i][1] for i in range(3)], [seg[k - i][2] for i in range(3)], seg[k][3]))
        sid += 1
    M, N = len(rows), n
    pick = [((2 * i + 1) * M) // (2 * N) for i in range(N)]
    df = pl.read_parquet(dataset)
    result = {"rows": df.height, "expected_rows": 3 * N, "available": M, "segments": sid, "max_abs_diff": {},
              "same_axis": True, "same_segment": True, "control_sign": {}}
    for ax, axis in enumerate("xyz"):
        d = df.filter(pl.col("axis") == axis)
        if d.height != N:
            result["same_axis"] = False
            continue
        exp = {"t": [], "e0": [], "e1": [], "e2": [], "de0": [], "de1": [], "de2": [], "u": []}
        segs = []
        for p in pick:
            sid, t, e, de, uu = rows[p]
            segs.append(sid)
            exp["t"].append(t)
            for i in range(3):
                exp[f"e{i}"].append(e[i][ax])
                exp[f"de{i}"].append(de[i][ax])
            exp["u"].append(uu[ax])
        for col, vals in exp.items():
            diff = float(np.max(np.abs(np.array(vals) - d[col].to_numpy())))
            result["max_abs_diff"][col] = max(result["max_abs_diff"].get(col, 0.0), diff)
        if segs != d["segment"].to_list():
            result["same_segment"] = False
        e0, uu = np.array(exp["e0"]), np.array(exp["u"])
        slope = np.sum((e0 - e0.mean()) * (uu - uu.mean())) / np.sum((e0 - e0.mean()) ** 2)
        result["control_sign"][axis] = 1 if slope >= 0 else -1
    return result


if __name__ == "__main__":
    main()
