#!/usr/bin/env python3
"""The flight of make_logs.py with every command published twice at the same time, the second
copy with its sign flipped (issue 20, item 6), written by rosbags, not dnnctl:

  make_duplicates.py bag1 OUT.bag   ROS 1 bag, the paper's topics (/bebop/cmd_vel Twist)
  make_duplicates.py db3 OUT_DIR    rosbag2 sqlite3 (/drone/cmd TwistStamped)
  make_duplicates.py KIND OUT once  the same flight with each command once

Both copies have the same log time (and header stamp): dnnctl keeps the first at each time
and counts the repeats.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import make_logs  # noqa: E402

if __name__ == "__main__":
    kind, out = sys.argv[1], sys.argv[2]
    if "once" not in sys.argv[3:]:
        plain = make_logs.flight

        def doubled(duration=30.0):
            poses, refs, cmds = plain(duration)
            twice = []
            for t, u in cmds:
                twice += [(t, u), (t, tuple(-x for x in u))]
            return poses, refs, twice

        make_logs.flight = doubled
    if kind == "bag1":
        make_logs.write_bag1(out, "none", 30.0, 0)
    elif kind == "db3":
        make_logs.write_rosbag2(out, "sqlite3")
    else:
        sys.exit(f"unknown kind {kind}")
