#!/usr/bin/env python3
"""Write the points of a scantwin PLY again with other tools, in the formats a user
brings to `scantwin measure`:

  open3d_ascii.ply    Open3D, ASCII PLY (double x y z, printed to 6 significant digits)
  open3d_binary.ply   Open3D, binary little-endian PLY (double x y z)
  open3d_binary.pcd   Open3D, PCD DATA binary
  open3d_ascii.pcd    Open3D, PCD DATA ascii
  open3d_lzf.pcd      Open3D, PCD DATA binary_compressed (LZF)
  plyfile_be.ply      plyfile, binary big-endian PLY, double z y x in that order among
                      extra properties (intensity, a normal), and a face element
  laspy.las           laspy, LAS 1.4 point format 6, 10 µm scale
  laspy.laz           laspy, the same, LAZ-compressed (lazrs)

Usage: write_clouds.py CLOUD.ply OUTDIR
Prints one JSON object: {"files": [name, ...], "points": N}.
Open3D is imported last and only if present: without it (or its libusb) the script
fails, naming what is missing, rather than writing a subset.
"""

import json
import os
import sys

import laspy
import numpy as np
from plyfile import PlyData, PlyElement


def main():
    cloud, out = sys.argv[1], sys.argv[2]
    vertex = PlyData.read(cloud)["vertex"]
    xyz = np.stack([vertex["x"], vertex["y"], vertex["z"]], axis=1).astype(np.float64)
    n = len(xyz)
    files = []

    # plyfile: big-endian doubles, another property order, extras, faces.
    rows = np.empty(
        n,
        dtype=[
            ("intensity", ">u2"),
            ("z", ">f8"),
            ("nx", ">f4"),
            ("y", ">f8"),
            ("x", ">f8"),
        ],
    )
    rows["intensity"] = np.arange(n) % 65536
    rows["z"], rows["y"], rows["x"] = xyz[:, 2], xyz[:, 1], xyz[:, 0]
    rows["nx"] = 0.0
    faces = np.array([([0, 1, 2],)], dtype=[("vertex_indices", "i4", (3,))])
    PlyData(
        [PlyElement.describe(rows, "vertex"), PlyElement.describe(faces, "face")],
        text=False,
        byte_order=">",
    ).write(os.path.join(out, "plyfile_be.ply"))
    files.append("plyfile_be.ply")

    # laspy: LAS 1.4 point format 6, 10 µm scale, offset at the minimum.
    header = laspy.LasHeader(point_format=6, version="1.4")
    header.scales = np.array([1e-5, 1e-5, 1e-5])
    header.offsets = np.floor(xyz.min(axis=0))
    las = laspy.LasData(header)
    las.x, las.y, las.z = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    las.write(os.path.join(out, "laspy.las"))
    las.write(os.path.join(out, "laspy.laz"), laz_backend=laspy.LazBackend.Lazrs)
    files += ["laspy.las", "laspy.laz"]

    import open3d as o3d

    pcd = o3d.geometry.PointCloud()
    pcd.points = o3d.utility.Vector3dVector(xyz)
    for name, ascii, compressed in [
        ("open3d_ascii.ply", True, False),
        ("open3d_binary.ply", False, False),
        ("open3d_binary.pcd", False, False),
        ("open3d_ascii.pcd", True, False),
        ("open3d_lzf.pcd", False, True),
    ]:
        path = os.path.join(out, name)
        if not o3d.io.write_point_cloud(
            path, pcd, write_ascii=ascii, compressed=compressed
        ):
            sys.exit(f"open3d could not write {path}")
        files.append(name)
    json.dump({"files": files, "points": n}, sys.stdout)


if __name__ == "__main__":
    main()
