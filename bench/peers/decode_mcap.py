#!/usr/bin/env python3
"""The Python peer of dnnctl's MCAP decoding (`decode_mcap/given_file` in
`cargo bench -p dnnctl-ingest --bench ingest`): decodes every ROS 2 message of an MCAP file
with Foxglove's `mcap` reader and `mcap-ros2-support` decoder, and prints the number of
messages, the seconds and the messages per second (file read and decoding both timed).

    python bench/peers/decode_mcap.py peer.mcap
"""

import json
import sys
import time

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def main():
    if len(sys.argv) != 2:
        sys.exit("usage: decode_mcap.py FILE.mcap")
    path = sys.argv[1]
    started = time.perf_counter()
    n = 0
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, _channel, _message, decoded in reader.iter_decoded_messages(log_time_order=False):
            n += 1
    seconds = time.perf_counter() - started
    print(f"{path}: decoded {n} messages in {seconds:.2f} s ({n / seconds:,.0f} msg/s)")
    print(json.dumps({"peer": "decode_mcap", "messages": n, "seconds": seconds, "msg_per_s": n / seconds}))


if __name__ == "__main__":
    main()
