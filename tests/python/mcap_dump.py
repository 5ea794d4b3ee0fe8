#!/usr/bin/env python3
"""Decodes every message of an MCAP with Foxglove's own readers (mcap, mcap-ros2-support,
mcap-ros1-support) and prints one JSON document on stdout:
{"profile", "library", "metadata": {name: {k: v}}, "compression": [...],
 "schemas": {topic: [name, encoding]}, "messages": [{"topic", "log_time", "publish_time",
 "sequence", "msg": {...}}]}.
Used by the interop tests: what dnnctl wrote must decode here to the same numbers.
Usage: mcap_dump.py FILE.mcap"""
import json
import sys

from mcap.reader import make_reader
from mcap.records import Chunk
from mcap.stream_reader import StreamReader
from mcap_ros1.decoder import DecoderFactory as Ros1Decoder
from mcap_ros2.decoder import DecoderFactory as Ros2Decoder


def plain(v):
    if isinstance(v, (bool, int, float, str)) or v is None:
        return v
    if isinstance(v, (list, tuple)):
        return [plain(x) for x in v]
    if isinstance(v, (bytes, bytearray)):
        return list(v)
    if isinstance(v, dict):
        return {k: plain(x) for k, x in v.items()}
    slots = getattr(v, "__slots__", None)
    if slots:
        return {k: plain(getattr(v, k)) for k in slots}
    if hasattr(v, "__dict__"):
        return {k: plain(x) for k, x in vars(v).items() if not k.startswith("_")}
    if hasattr(v, "tolist"):
        return v.tolist()
    return str(v)


def main():
    path = sys.argv[1]
    out = {"metadata": {}, "messages": [], "schemas": {}, "compression": []}
    with open(path, "rb") as f:
        for rec in StreamReader(f, skip_magic=False, emit_chunks=True).records:
            if isinstance(rec, Chunk):
                out["compression"].append(rec.compression)
    with open(path, "rb") as f:
        r = make_reader(f, decoder_factories=[Ros2Decoder(), Ros1Decoder()])
        h = r.get_header()
        out["profile"] = h.profile
        out["library"] = h.library
        for m in r.iter_metadata():
            out["metadata"][m.name] = dict(m.metadata)
        for schema, channel, message, decoded in r.iter_decoded_messages(log_time_order=False):
            out["schemas"][channel.topic] = [schema.name, schema.encoding, channel.message_encoding]
            out["messages"].append({
                "topic": channel.topic,
                "log_time": message.log_time,
                "publish_time": message.publish_time,
                "sequence": message.sequence,
                "msg": plain(decoded),
            })
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main()
