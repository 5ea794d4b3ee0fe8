#!/usr/bin/env python3
"""Wall time and peak memory of `dnnctl ingest` per container, on logs written by rosbags
(a third-party writer; the flights of tests/python/make_logs.py):

  python bench/big_logs.py                      # a 60 s flight + a 30 Hz camera, >= 2 GB each
  python bench/big_logs.py --seconds 180 --gb 0 --containers mcap,bag,db3,ulog,csv
                                                # a 3-minute flight of each container
  python bench/big_logs.py --cameras 4 --containers mcap   # a 4-camera rig, 2 GB

Containers: a rosbag2 folder with MCAP storage, a ROS 1 bag (uncompressed, as `rosbag record`
writes by default), a rosbag2 folder with sqlite3 storage (all three by rosbags), a PX4 ULog
(pyulog's writer, tests/python/make_ulog.py; no camera) and a Crazyflie-style CSV
(tests/python/make_csv_exports.py, read with the README's mapping; no camera). The camera
topic (sensor_msgs/CompressedImage, random bytes) fills the size; ingest reads none of it.
With --cameras N (MCAP and sqlite3) N cameras are triggered together at 30/N Hz (the same
size): rosbags closes a chunk after 1 MiB, so with one camera every chunk holds a frame and
flight messages, with several some chunks hold frames only (what MCAP chunk skipping skips). The logs
go to --dir (default /tmp/dnnctl-big-logs, not the repository) and are kept for reruns
(--fresh writes them again; --cold evicts the log from the page cache before each run, so
that it is read from disk). Wall time, CPU time (user + system) and peak RSS are dnnctl's
own, taken with GNU time (/usr/bin/time, forking dnnctl itself: a child forked from this
Python would inherit Python's resident pages into its ru_maxrss).
Prints one Markdown table row per container.
"""
import argparse
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests", "python"))
import make_logs  # noqa: E402


def size_of(p):
    if os.path.isdir(p):
        return sum(os.path.getsize(os.path.join(p, f)) for f in os.listdir(p))
    return os.path.getsize(p)


CRAZYFLIE_MAPPING = """[csv]
time = "timeTick"
time_unit = "ms"
position = ["stateX", "stateY", "stateZ"]
velocity = ["stateVX", "stateVY", "stateVZ"]
yaw = "stateYaw"
reference_position = ["target_x", "target_y", "target_z"]
command = ["ctrl_pitch", "ctrl_roll", "ctrl_vz"]
where = "target_z > 0.2"
[csv.fields]
stateYaw = { unit = "deg" }
ctrl_pitch = { unit = "deg", sign = -1 }
ctrl_roll = { unit = "deg" }
"""


def write(kind, path, seconds, camera_bytes, cameras):
    if kind == "bag":
        make_logs.write_bag1(path, "none", seconds, camera_bytes)
    elif kind == "ulog":
        subprocess.run([sys.executable, os.path.join(HERE, "..", "tests", "python", "make_ulog.py"),
                        path, "--seconds", str(seconds)], check=True)
    elif kind == "csv":
        import make_csv_exports
        make_csv_exports.crazyflie(path, seconds)
        with open(path + ".toml", "w") as f:
            f.write(CRAZYFLIE_MAPPING)
    else:
        from rosbags.rosbag2 import StoragePlugin
        plugin = StoragePlugin.MCAP if kind == "mcap" else StoragePlugin.SQLITE3
        make_logs.write_rosbags(path, plugin=plugin, seconds=seconds, camera_bytes=camera_bytes,
                                camera_hz=30.0 / cameras, cameras=cameras)


def flight_messages(kind, seconds, path):
    """Messages (rows for CSV) of the flight's topics."""
    if kind == "ulog":
        from pyulog import ULog
        return "%d samples" % sum(len(d.data["timestamp"]) for d in ULog(path).data_list)
    if kind == "csv":
        return "%d rows" % int(seconds * 100)
    poses, refs, cmds = (len(x) for x in make_logs.flight(seconds))
    return str(poses + refs + cmds)


def evict(path):
    """Drops the log's pages from the page cache (this file only, posix_fadvise), so that the
    run reads it from disk."""
    files = [os.path.join(path, f) for f in os.listdir(path)] if os.path.isdir(path) else [path]
    for f in files:
        fd = os.open(f, os.O_RDONLY)
        os.posix_fadvise(fd, 0, 0, os.POSIX_FADV_DONTNEED)
        os.close(fd)


def run(cmd):
    """(wall s, CPU s (user + system), peak RSS MB) of the child.

    Through GNU time (/usr/bin/time), which forks dnnctl itself: a child forked from this
    Python process starts with Python's resident pages, and its ru_maxrss is never below
    them (50 MB with numpy, rosbags and pyulog loaded), whatever dnnctl uses."""
    t0 = time.perf_counter()
    with tempfile.NamedTemporaryFile("r") as rep:
        p = subprocess.run(["/usr/bin/time", "-o", rep.name, "-f", "%M %U %S"] + cmd,
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        wall = time.perf_counter() - t0
        if p.returncode != 0:
            sys.exit(f"{' '.join(cmd)} failed:\n{p.stderr.decode()}")
        rss_kb, user, system = rep.read().split()[-3:]
    return wall, float(user) + float(system), float(rss_kb) / 1024.0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--gb", type=float, default=2.0, help="size of each log, filled by the camera (0: none)")
    ap.add_argument("--dir", default="/tmp/dnnctl-big-logs")
    ap.add_argument("--dnnctl", default=os.path.join(HERE, "..", "target", "release", "dnnctl"))
    ap.add_argument("--containers", default="mcap,bag,db3")
    ap.add_argument("--runs", type=int, default=2)
    ap.add_argument("--cameras", type=int, default=1, help="cameras triggered together (MCAP, sqlite3)")
    ap.add_argument("--fresh", action="store_true")
    ap.add_argument("--cold", action="store_true", help="evict the log from the page cache before each run")
    a = ap.parse_args()
    os.makedirs(a.dir, exist_ok=True)
    print("| container | size | messages of the flight | wall (s), each run | CPU (s), each run | peak RSS (MB), each run |")
    print("|---|---|---|---|---|---|")
    for kind in a.containers.split(","):
        cams = a.cameras if kind in ("mcap", "db3") else 1
        cam = int(a.gb * 1e9 / (30 * a.seconds)) if kind in ("mcap", "bag", "db3") else 0
        ext = {"bag": ".bag", "ulog": ".ulg", "csv": ".csv"}.get(kind, "")
        name = f"{kind}_{int(a.seconds)}s_{cam}B" + (f"_{cams}cams" if cams > 1 else "") + ext
        path = os.path.join(a.dir, name)
        if a.fresh and os.path.exists(path):
            subprocess.run(["rm", "-rf", path], check=True)
        if not os.path.exists(path):
            t0 = time.perf_counter()
            write(kind, path, a.seconds, cam, cams)
            print(f"(wrote {path}, {size_of(path) / 1e9:.2f} GB, in {time.perf_counter() - t0:.0f} s)",
                  file=sys.stderr)
        out = os.path.join(a.dir, "out", f"{kind}.parquet")
        walls, cpus, rss = [], [], []
        for _ in range(a.runs):
            mapping = ["--mapping", path + ".toml"] if kind == "csv" else []
            if a.cold:
                evict(path)
            w, c, r = run([a.dnnctl, "--quiet", "ingest", path, "-o", out, "--samples-per-axis", "2000"] + mapping)
            walls.append(w)
            cpus.append(c)
            rss.append(r)
        size = size_of(path)
        size = f"{size / 1e9:.2f} GB" if size >= 1e8 else f"{size / 1e6:.1f} MB"
        print(f"| {kind} | {size} | {flight_messages(kind, a.seconds, path)} | "
              f"{' / '.join(f'{w:.2f}' for w in walls)} | {' / '.join(f'{c:.2f}' for c in cpus)} | "
              f"{' / '.join(f'{r:.0f}' for r in rss)} |")


if __name__ == "__main__":
    main()
