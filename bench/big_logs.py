#!/usr/bin/env python3
"""Wall time and peak memory of `dnnctl ingest` per container, on logs written by rosbags
(a third-party writer; the flights of tests/python/make_logs.py):

  python bench/big_logs.py                      # a 60 s flight + a 30 Hz camera, >= 2 GB each
  python bench/big_logs.py --seconds 180 --gb 0 # a 3-minute flight, no camera

Containers: a rosbag2 folder with MCAP storage, a ROS 1 bag (uncompressed, as `rosbag record`
writes by default) and a rosbag2 folder with sqlite3 storage. The camera topic
(sensor_msgs/CompressedImage, random bytes) fills the size; ingest reads none of it. The logs
go to --dir (default /tmp/dnnctl-big-logs, not the repository) and are kept for reruns
(--fresh writes them again). Peak RSS is the child's own (wait4's ru_maxrss).
Prints one Markdown table row per container.
"""
import argparse
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests", "python"))
import make_logs  # noqa: E402


def size_of(p):
    if os.path.isdir(p):
        return sum(os.path.getsize(os.path.join(p, f)) for f in os.listdir(p))
    return os.path.getsize(p)


def write(kind, path, seconds, camera_bytes):
    from rosbags.rosbag2 import StoragePlugin
    if kind == "bag":
        make_logs.write_bag1(path, "none", seconds, camera_bytes)
    else:
        plugin = StoragePlugin.MCAP if kind == "mcap" else StoragePlugin.SQLITE3
        make_logs.write_rosbags(path, plugin=plugin, seconds=seconds, camera_bytes=camera_bytes)


def run(cmd):
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, ru = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t0
    err = p.stderr.read().decode()
    if status != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{err}")
    return wall, ru.ru_maxrss / 1024.0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--gb", type=float, default=2.0, help="size of each log, filled by the camera")
    ap.add_argument("--dir", default="/tmp/dnnctl-big-logs")
    ap.add_argument("--dnnctl", default=os.path.join(HERE, "..", "target", "release", "dnnctl"))
    ap.add_argument("--containers", default="mcap,bag,db3")
    ap.add_argument("--runs", type=int, default=2)
    ap.add_argument("--fresh", action="store_true")
    a = ap.parse_args()
    camera = int(a.gb * 1e9 / (30 * a.seconds)) if a.gb > 0 else 0
    os.makedirs(a.dir, exist_ok=True)
    print("| container | size | messages of the flight | wall (s), each run | peak RSS (MB), each run |")
    print("|---|---|---|---|---|")
    for kind in a.containers.split(","):
        name = f"{kind}_{int(a.seconds)}s_{camera}B" + (".bag" if kind == "bag" else "")
        path = os.path.join(a.dir, name)
        if a.fresh and os.path.exists(path):
            subprocess.run(["rm", "-rf", path], check=True)
        if not os.path.exists(path):
            t0 = time.perf_counter()
            write(kind, path, a.seconds, camera)
            print(f"(wrote {path}, {size_of(path) / 1e9:.2f} GB, in {time.perf_counter() - t0:.0f} s)",
                  file=sys.stderr)
        out = os.path.join(a.dir, "out", f"{kind}.parquet")
        walls, rss = [], []
        for _ in range(a.runs):
            w, r = run([a.dnnctl, "--quiet", "ingest", path, "-o", out, "--samples-per-axis", "2000"])
            walls.append(w)
            rss.append(r)
        poses, refs, cmds = (len(x) for x in make_logs.flight(a.seconds))
        print(f"| {kind} | {size_of(path) / 1e9:.2f} GB | {poses + refs + cmds} | "
              f"{' / '.join(f'{w:.2f}' for w in walls)} | {' / '.join(f'{r:.0f}' for r in rss)} |")


if __name__ == "__main__":
    main()
