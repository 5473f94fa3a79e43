#!/usr/bin/env python3
"""The lidar's two samplings side by side: the X4 as the device samples
(`sampling = "device"`, at the calm capture's 8.36 Hz) and the fixed grid of 714 beams at
7 Hz (the default), on the reference robot with the same seeds.

Per sampling and seed, as `scripts/robot-acceptance.py` runs a robot: `simulate` the
`calibration-wide` circle and the `lab` loop (the paper's mount error, 2 % slip),
`calibrate` the mount from the circle, `map` the lab with it, `measure` the room. Printed: the calibration's angle errors (mrad and in its
reported σ), the lab's cloud error RMS against truth and the L1/L2/L3 errors, then the
mean |error| of each over the seeds.

    scripts/lidar-model-comparison.py [--bin target/release/scantwin] [--seeds 1,2,3] [--out DIR]
"""

import argparse
import importlib.util
import pathlib
import statistics
import subprocess

ROOT = pathlib.Path(__file__).resolve().parent.parent
# The reference robot; each sampling appends its keys to its [lidar] table.
ROBOT = (ROOT / "tests/fixtures/robots/reference.toml").read_text()
SAMPLINGS = {
    "device": 'sampling = "device"\nscan_rate_hz = 8.36\n',
    "grid": "",
}


def robot_acceptance():
    """`scripts/robot-acceptance.py`, whose `one` runs simulate, calibrate, map, measure."""
    path = ROOT / "scripts/robot-acceptance.py"
    spec = importlib.util.spec_from_file_location("robot_acceptance", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bin", default=str(ROOT / "target/release/scantwin"))
    parser.add_argument("--seeds", default="1,2,3")
    parser.add_argument("--out", default=str(ROOT / "out/lidar-model-comparison"))
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    out = pathlib.Path(args.out)
    one = robot_acceptance().one
    results = {}
    for name, extra in SAMPLINGS.items():
        robot = out / f"{name}.toml"
        robot.parent.mkdir(parents=True, exist_ok=True)
        robot.write_text(ROBOT + extra)
        for seed in seeds:
            results[(name, seed)] = one(args.bin, robot, seed, out / name / str(seed))
    print("| sampling | seed | α β γ error (mrad) | in σ | cloud RMS (mm) | L1 / L2 / L3 error (mm) |")
    print("| --- | --- | --- | --- | --- | --- |")
    for (name, seed), r in results.items():
        angles = " ".join(f"{e:+.2f}" for e in r["error_mrad"])
        sigmas = " ".join(f"{s:+.1f}" for s in r["error_sigmas"])
        dims = " / ".join(f"{e * 1e3:+.1f}" for e in r["dims_m"].values())
        print(f"| {name} | {seed} | {angles} | {sigmas} | {r['cloud_rms_m'] * 1e3:.1f} | {dims} |")
    print()
    print("| sampling | mean abs α β γ error (mrad) | mean cloud RMS (mm) | mean abs L1 / L2 / L3 (mm) |")
    print("| --- | --- | --- | --- |")
    for name in SAMPLINGS:
        rows = [results[(name, s)] for s in seeds]
        angles = " ".join(f"{statistics.mean(abs(r['error_mrad'][k]) for r in rows):.2f}"
                          for k in range(3))
        cloud = statistics.mean(r["cloud_rms_m"] for r in rows) * 1e3
        dims = " / ".join(f"{statistics.mean(abs(r['dims_m'][d]) for r in rows) * 1e3:.1f}"
                          for d in rows[0]["dims_m"])
        print(f"| {name} | {angles} | {cloud:.1f} | {dims} |")


if __name__ == "__main__":
    main()
