#!/usr/bin/env python3
"""Read a PLY point cloud with plyfile and print, as one JSON object on stdout, what it
decoded: format, comments, each element's name, count and properties (name and numpy
dtype), and the vertex element's rows as lists in property order.

JSON has no NaN or infinity: non-finite floats are printed as the strings "NaN",
"Infinity" and "-Infinity"; finite ones exactly (a float32 is printed as its double).

Usage: read_ply.py CLOUD.ply
"""

import json
import math
import sys

from plyfile import PlyData


def number(value):
    value = value.item()  # numpy scalar -> Python int or float (float32 widened exactly)
    if isinstance(value, float) and not math.isfinite(value):
        if math.isnan(value):
            return "NaN"
        return "Infinity" if value > 0 else "-Infinity"
    return value


def main(path):
    ply = PlyData.read(path)
    elements = [
        {
            "name": e.name,
            "count": e.count,
            "properties": [[p.name, str(e.data.dtype[p.name])] for p in e.properties],
        }
        for e in ply.elements
    ]
    vertex = ply["vertex"]
    names = [p.name for p in vertex.properties]
    rows = [[number(row[name]) for name in names] for row in vertex.data]
    json.dump(
        {
            "format": "ascii"
            if ply.text
            else {"<": "binary_little_endian", ">": "binary_big_endian"}[ply.byte_order],
            "byte_order": ply.byte_order,
            "comments": ply.comments,
            "elements": elements,
            "vertex": rows,
        },
        sys.stdout,
        allow_nan=False,
    )
    sys.stdout.write("\n")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
