#!/usr/bin/env python3
"""Decode an MCAP recording with the MCAP project's own Python readers (mcap,
mcap-ros2-support) and print, as one JSON object on stdout, everything they decoded:
header, metadata records (their `json` values parsed), channels, statistics and every
message (in file order) converted field by field from the decoded ROS 2 objects.

JSON has no NaN or infinity: non-finite floats are printed as the strings "NaN",
"Infinity" and "-Infinity". Floats are otherwise printed exactly (shortest repr of the
double; a float32 field is the double of the float32 the decoder read).

Usage: read_mcap.py RECORDING.mcap
"""

import json
import math
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def to_json(value):
    if value is None or isinstance(value, (bool, int, str)):
        return value
    if isinstance(value, float):
        if math.isfinite(value):
            return value
        if math.isnan(value):
            return "NaN"
        return "Infinity" if value > 0 else "-Infinity"
    if isinstance(value, (bytes, bytearray)):
        return list(value)
    if isinstance(value, (list, tuple)):
        return [to_json(v) for v in value]
    if hasattr(value, "tolist"):  # numpy arrays and scalars
        return to_json(value.tolist())
    if hasattr(value, "__slots__"):  # decoded ROS 2 messages
        return {name: to_json(getattr(value, name)) for name in value.__slots__}
    raise TypeError(f"cannot convert {type(value).__name__} to JSON")


def main(path):
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        summary = reader.get_summary()
        metadata = {}
        for record in reader.iter_metadata():
            entry = dict(record.metadata)
            if "json" in entry:
                entry["json"] = json.loads(entry["json"])
            metadata[record.name] = entry
        channels = sorted(
            (
                {
                    "id": c.id,
                    "topic": c.topic,
                    "message_encoding": c.message_encoding,
                    "schema": summary.schemas[c.schema_id].name,
                    "schema_encoding": summary.schemas[c.schema_id].encoding,
                }
                for c in summary.channels.values()
            ),
            key=lambda c: c["id"],
        )
        stats = summary.statistics
        statistics = {
            "message_count": stats.message_count,
            "chunk_count": stats.chunk_count,
            "channel_message_counts": {
                summary.channels[cid].topic: n
                for cid, n in stats.channel_message_counts.items()
            },
        }
        messages = [
            {
                "topic": channel.topic,
                "schema": schema.name,
                "log_time_ns": message.log_time,
                "publish_time_ns": message.publish_time,
                "sequence": message.sequence,
                "msg": to_json(decoded),
            }
            for schema, channel, message, decoded in reader.iter_decoded_messages(
                log_time_order=False
            )
        ]
    json.dump(
        {
            "profile": header.profile,
            "library": header.library,
            "metadata": metadata,
            "channels": channels,
            "statistics": statistics,
            "messages": messages,
        },
        sys.stdout,
        allow_nan=False,
    )
    sys.stdout.write("\n")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
