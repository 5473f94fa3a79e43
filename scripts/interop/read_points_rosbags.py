#!/usr/bin/env python3
"""Decode the `/scan/points` messages of an MCAP recording with `rosbags` (its ROS 2
Humble type store's own CDR deserialiser, independent of the MCAP project's) and print
them as one JSON object on stdout: `{"messages": [{"topic", "sequence", "msg"}]}` in
file order, `msg` the PointCloud2 field by field (`data` as a list of bytes). The MCAP
records are read with `mcap` without decoding; rosbags turns each message's bytes into
a `sensor_msgs/msg/PointCloud2`.

Usage: read_points_rosbags.py RECORDING.mcap
"""

import json
import sys

from mcap.reader import make_reader
from rosbags.typesys import Stores, get_typestore

TOPIC = "/scan/points"


def to_json(value):
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, (bytes, bytearray)):
        return list(value)
    if isinstance(value, (list, tuple)):
        return [to_json(v) for v in value]
    if hasattr(value, "tolist"):  # numpy arrays
        return to_json(value.tolist())
    if hasattr(value, "__dataclass_fields__"):  # rosbags messages
        return {
            name: to_json(getattr(value, name))
            for name in value.__dataclass_fields__
            if not name.startswith("__")
        }
    raise TypeError(f"cannot convert {type(value).__name__} to JSON")


def main(path):
    store = get_typestore(Stores.ROS2_HUMBLE)
    messages = []
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if channel.topic != TOPIC:
                continue
            decoded = store.deserialize_cdr(message.data, "sensor_msgs/msg/PointCloud2")
            messages.append(
                {
                    "topic": channel.topic,
                    "schema": schema.name,
                    "sequence": message.sequence,
                    "msg": to_json(decoded),
                }
            )
    json.dump({"messages": messages}, sys.stdout, allow_nan=False)
    sys.stdout.write("\n")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
