"""Writes a ROS 1 bag of a flight from the CSV log `dnnctl fly` wrote (scripts/test-ros.sh's
replay test, issue 24): per control step the estimate the PID used as `nav_msgs/Odometry` on
/odom (pose, and the world-frame velocity as its twist, `child_frame_id` empty so that readers
take it in the header's frame), the reference as `nav_msgs/Odometry` on /reference and the
PID's command as `geometry_msgs/Twist` on /bebop/cmd_vel, every message stamped (header and
record time) at the step's time plus START_S. Each number is the CSV's, read back to the same
bits (the CSV holds shortest round-trip decimals), so shadow mode and the node see one flight.
With REFERENCE.csv, the reference also as the file `dnnctl evaluate --reference` takes (t_s
from the flight's start, x_m, y_m, z_m, vx_m_s, vy_m_s, vz_m_s), for dnnctl_node's
~reference_file. Run with Debian's python3 (python3-rosbag):
    /usr/bin/python3 tests/ros/make_bag.py FLIGHT.csv OUT.bag [REFERENCE.csv]
"""
import csv
import sys

import rosbag
import rospy
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry

START_S = 1000.0  # the stamps' origin, as the simulator node's ~start_time


def odometry(row, prefix, stamp, seq):
    m = Odometry()
    m.header.seq = seq
    m.header.stamp = stamp
    m.header.frame_id = "world"
    m.child_frame_id = ""  # the twist in the header's (world) frame
    p, q, v = m.pose.pose.position, m.pose.pose.orientation, m.twist.twist.linear
    p.x, p.y, p.z = (float(row[prefix + k]) for k in ("x_m", "y_m", "z_m"))
    q.x, q.y, q.z, q.w = (float(row[prefix + k]) for k in ("qx", "qy", "qz", "qw"))
    v.x, v.y, v.z = (float(row[prefix + k]) for k in ("vx_m_s", "vy_m_s", "vz_m_s"))
    return m


def command(row):
    m = Twist()
    m.linear.x = float(row["cmd_pitch_rad"])
    m.linear.y = float(row["cmd_roll_rad"])
    m.linear.z = float(row["cmd_vz_m_s"])
    m.angular.z = float(row["cmd_yaw_rate_rad_s"])
    return m


REFERENCE_COLUMNS = ["t_s", "x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s"]


def write_reference(flight, path):
    with open(flight, newline="") as f, open(path, "w", newline="") as out:
        w = csv.writer(out)
        w.writerow(REFERENCE_COLUMNS)
        for row in csv.DictReader(f):
            w.writerow([row["t_s"]] + [row["ref_" + c] for c in REFERENCE_COLUMNS[1:]])


def main():
    flight, out = sys.argv[1], sys.argv[2]
    if len(sys.argv) > 3:
        write_reference(flight, sys.argv[3])
    steps = 0
    with open(flight, newline="") as f, rosbag.Bag(out, "w") as bag:
        for seq, row in enumerate(csv.DictReader(f)):
            stamp = rospy.Time.from_sec(START_S + float(row["t_s"]))
            bag.write("/odom", odometry(row, "", stamp, seq), stamp)
            bag.write("/reference", odometry(row, "ref_", stamp, seq), stamp)
            bag.write("/bebop/cmd_vel", command(row), stamp)
            steps += 1
    print(f"make_bag.py: {steps} control steps of {flight} in {out}")


if __name__ == "__main__":
    main()
