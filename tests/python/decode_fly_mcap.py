"""Decode a `dnnctl fly` MCAP with Foxglove's own Python readers (mcap + mcap-ros2-support)
and print, as JSON, what the Rust test compares with the simulation: the profile, the schemas,
message counts per topic, the metadata record, and every decoded value of /odom, /reference,
/cmd_vel and /ground_truth (plus the /pose values)."""
import json
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def stamp(h):
    return h.stamp.sec + h.stamp.nanosec * 1e-9


def odom(m):
    p, o = m.pose.pose.position, m.pose.pose.orientation
    v, w = m.twist.twist.linear, m.twist.twist.angular
    return [stamp(m.header), p.x, p.y, p.z, o.x, o.y, o.z, o.w, v.x, v.y, v.z, w.x, w.y, w.z,
            m.header.frame_id, m.child_frame_id]


def main(path):
    out = {"topics": {}, "schemas": {}, "values": {}, "metadata": {}}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        out["profile"] = header.profile
        for md in reader.iter_metadata():
            out["metadata"][md.name] = dict(md.metadata)
        last_log_time = -1
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
            assert message.log_time >= last_log_time, "log times must not decrease"
            last_log_time = message.log_time
            t = channel.topic
            out["topics"][t] = out["topics"].get(t, 0) + 1
            out["schemas"][t] = [schema.name, schema.encoding, channel.message_encoding]
            vals = out["values"].setdefault(t, [])
            if t in ("/odom", "/reference", "/ground_truth"):
                vals.append(odom(decoded))
            elif t == "/cmd_vel":
                vals.append([message.log_time * 1e-9, decoded.linear.x, decoded.linear.y,
                             decoded.linear.z, decoded.angular.z])
            elif t == "/pose":
                p, o = decoded.pose.position, decoded.pose.orientation
                vals.append([stamp(decoded.header), p.x, p.y, p.z, o.x, o.y, o.z, o.w,
                             decoded.header.frame_id])
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main(sys.argv[1])
