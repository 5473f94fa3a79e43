#!/usr/bin/env python3
"""Read a LAS or LAZ point cloud with laspy (LAZ through its lazrs backend) and print,
as one JSON object on stdout, what it decoded: version, point format id, point count,
scales, offsets, bounds (mins, maxs) and global encoding from the header, and the points
as rows [x, y, z, gps_time, point_source_id] with x, y, z scaled to metres.

Usage: read_las.py CLOUD.las|CLOUD.laz
"""

import json
import sys

import laspy


def main(path):
    las = laspy.read(path)
    header = las.header
    rows = [
        [float(x), float(y), float(z), float(t), int(s)]
        for x, y, z, t, s in zip(las.x, las.y, las.z, las.gps_time, las.point_source_id)
    ]
    json.dump(
        {
            "version": str(header.version),
            "point_format": header.point_format.id,
            "point_count": int(header.point_count),
            "scales": [float(v) for v in header.scales],
            "offsets": [float(v) for v in header.offsets],
            "mins": [float(v) for v in header.mins],
            "maxs": [float(v) for v in header.maxs],
            "compressed": header.are_points_compressed,
            "points": rows,
        },
        sys.stdout,
        allow_nan=False,
    )
    sys.stdout.write("\n")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
