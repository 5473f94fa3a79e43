#!/usr/bin/env python3
"""The generated rooms' sweep as a table per slip: median and worst |error| of L1, L2, L3,
the worst cloud error over the lidar's noise, and the runs whose default map has a
larger trajectory RMS than their EKF-only map; rooms up to 9.5 m long apart from the
longer ones.

    scantwin sweep --param room=0..20 --param slip=0,0.02,0.05 --out rooms.csv
    scripts/rooms-table.py rooms.csv [--bin target/release/scantwin]

Each room's length is read from the scene `scantwin scenes generate --seed N` writes.
"""

import argparse
import csv
import pathlib
import re
import statistics
import subprocess
import tempfile

ROOT = pathlib.Path(__file__).resolve().parent.parent
LONG_M = 9.5


def room_length_m(binary, room, tmp):
    path = pathlib.Path(tmp) / f"room-{room}.toml"
    subprocess.run([binary, "scenes", "generate", "--seed", str(room), "--out", str(path)],
                   check=True, stdout=subprocess.DEVNULL)
    match = re.search(r"generated room \d+: \w+, ([\d.]+) x ([\d.]+) x", path.read_text())
    return max(float(match.group(1)), float(match.group(2)))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("csv")
    parser.add_argument("--bin", default=str(ROOT / "target/release/scantwin"))
    args = parser.parse_args()
    rows = list(csv.DictReader(open(args.csv)))
    with tempfile.TemporaryDirectory() as tmp:
        length = {r: room_length_m(args.bin, r, tmp) for r in sorted({r["room"] for r in rows})}
    long = sorted((r for r in length if length[r] > LONG_M), key=int)
    print(f"rooms longer than {LONG_M} m: "
          + (", ".join(f"{r} ({length[r]:.2f} m)" for r in long) or "none"))
    print()
    print("| slip | rooms | L1 median / worst (mm) | L2 median / worst (mm) | "
          "L3 median / worst (mm) | cloud ÷ noise, worst | default traj > EKF-only |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    slips = sorted({r["slip"] for r in rows}, key=float)
    for name, keep in [(f"≤ {LONG_M} m", lambda r: r["room"] not in long),
                       (f"> {LONG_M} m", lambda r: r["room"] in long)]:
        for slip in slips:
            runs = [r for r in rows if r["slip"] == slip and keep(r)]
            if not runs:
                continue
            cells = []
            for dim in ["L1", "L2", "L3"]:
                errors = [abs(float(r[f"dim_{dim}_err_m"])) * 1e3 for r in runs]
                cells.append(f"{statistics.median(errors):.1f} / {max(errors):.1f}")
            ratio = max(float(r["cloud_noise_ratio"]) for r in runs)
            worse = [r["room"] for r in runs if float(r["traj_rms_m"]) > float(r["traj_ekf_rms_m"])]
            print(f"| {slip} | {name} ({len(runs)}) | " + " | ".join(cells)
                  + f" | {ratio:.2f} | {', '.join(worse) or 'none'} |")


if __name__ == "__main__":
    main()
