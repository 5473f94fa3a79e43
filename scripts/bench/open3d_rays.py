#!/usr/bin/env python3
"""Open3D's Embree ray caster on the rays `scantwin bench rays` casts, for a side-by-side
ratio on one machine.

  open3d_rays.py write-scene MESH.obj RANDOM.bin [--triangles N] [--rays N]
      writes a 10 x 6 x 3 m room (12 triangles) holding a UV sphere of about N
      triangles as MESH.obj, and N random rays inside the room (uniform origins,
      uniform directions) as RANDOM.bin;
  open3d_rays.py cast MESH RAYS.bin [--threads 1]
      casts RAYS.bin against MESH with Open3D's RaycastingScene and prints
      `N.NN M rays/s` and the hit fraction (best of 3, the BVH built before timing).

RAYS.bin: little-endian float32, six per ray (origin xyz, unit direction xyz).
"""
import argparse
import time

import numpy as np
import open3d as o3d

REACH_M = 10.0  # the X4's range, as `bench rays` casts


def write_scene(a):
    res = max(4, int((a.triangles / 2) ** 0.5))
    sphere = o3d.geometry.TriangleMesh.create_sphere(radius=1.0, resolution=res)
    sphere.translate([0.0, 0.0, 1.2])
    room = o3d.geometry.TriangleMesh.create_box(10.0, 6.0, 3.0)
    room.translate([-5.0, -3.0, 0.0])
    mesh = sphere + room
    o3d.io.write_triangle_mesh(a.mesh, mesh, write_vertex_normals=False)
    rng = np.random.default_rng(7)
    n = a.rays
    org = np.stack([rng.uniform(-4.5, 4.5, n), rng.uniform(-2.5, 2.5, n), rng.uniform(0.1, 2.9, n)], 1)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    np.hstack([org, d]).astype("<f4").tofile(a.rays_file)
    print(f"wrote {a.mesh} ({len(mesh.triangles)} triangles) and {n} rays to {a.rays_file}")


def cast(a):
    mesh = o3d.io.read_triangle_mesh(a.mesh)
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(mesh))
    rays = np.fromfile(a.rays_file, dtype="<f4").reshape(-1, 6)
    tensor = o3d.core.Tensor(rays)
    scene.cast_rays(tensor[:1000], nthreads=a.threads)  # builds the BVH
    best = None
    for _ in range(3):
        t = time.perf_counter()
        hits = scene.cast_rays(tensor, nthreads=a.threads)
        dt = time.perf_counter() - t
        best = dt if best is None else min(best, dt)
    t_hit = hits["t_hit"].numpy()
    fraction = float((t_hit <= REACH_M).mean())
    print(
        f"{a.mesh}: {len(mesh.triangles)} triangles; {len(rays)} rays of {a.rays_file}: "
        f"{len(rays) / best / 1e6:.2f} M rays/s, hit fraction {fraction:.4f} "
        f"(Open3D RaycastingScene, {a.threads} thread(s), best of 3)"
    )


ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
sub = ap.add_subparsers(dest="command", required=True)
w = sub.add_parser("write-scene")
w.add_argument("mesh")
w.add_argument("rays_file")
w.add_argument("--triangles", type=int, default=200_000)
w.add_argument("--rays", type=int, default=2_000_000)
c = sub.add_parser("cast")
c.add_argument("mesh")
c.add_argument("rays_file")
c.add_argument("--threads", type=int, default=1)
a = ap.parse_args()
{"write-scene": write_scene, "cast": cast}[a.command](a)
