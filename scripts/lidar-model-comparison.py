#!/usr/bin/env python3
"""The lidar's two samplings side by side: the X4 as the device samples
(`sampling = "device"`, at the calm capture's 8.36 Hz) and the fixed grid of 714 beams at
7 Hz (the default), on the reference robot with the same seeds.

Per sampling and seed: `simulate` the `calibration-wide` circle and the `lab` loop
(the paper's mount error, 2 % slip), `calibrate` the mount from the circle, `map` the lab
with it, `measure` the room. Printed: the calibration's angle errors (mrad and in its
reported σ), the lab's cloud error RMS against truth and the L1/L2/L3 errors, then the
mean |error| of each over the seeds.

    scripts/lidar-model-comparison.py [--bin target/release/scantwin] [--seeds 1,2,3] [--out DIR]
"""

import argparse
import json
import pathlib
import statistics
import subprocess

ROOT = pathlib.Path(__file__).resolve().parent.parent
MOUNT_ERROR = "-0.0058,0.0126,0.0355"
SLIP = "0.02"
ROBOT = """format = 1

[drive]
wheel_radius_m = 0.035
wheel_separation_m = 0.2

[lidar]
xyz_m = [0.15, 0.0, 0.30]
"""
SAMPLINGS = {
    "device": 'sampling = "device"\nscan_rate_hz = 8.36\n',
    "grid": "",
}


def run(binary, *args):
    subprocess.run([binary, *map(str, args)], check=True, stdout=subprocess.DEVNULL)


def one(binary, robot, seed, out):
    out.mkdir(parents=True, exist_ok=True)
    common = ["--robot", robot, "--seed", seed, f"--mount-error={MOUNT_ERROR}", "--slip", SLIP]
    run(binary, "simulate", "--scene", "calibration-wide", "--out", out / "circle", *common)
    run(binary, "calibrate", out / "circle/recording.mcap", "--out", out / "cal.toml",
        "--report", out / "cal.json")
    run(binary, "simulate", "--scene", "lab", "--out", out / "lab", *common)
    run(binary, "map", out / "lab/recording.mcap", "--calibration", out / "cal.toml",
        "--out", out / "lab.ply", "--report", out / "map.json")
    run(binary, "measure", out / "lab.ply", "--truth", out / "lab/truth.json",
        "--report", out / "measure.json")
    cal = json.loads((out / "cal.json").read_text())
    cloud = json.loads((out / "map.json").read_text())
    measured = json.loads((out / "measure.json").read_text())
    return {
        "error_mrad": [e * 1e3 for e in cal["truth"]["error_rad"]],
        "error_sigmas": cal["truth"]["error_sigmas"],
        "cloud_rms_m": cloud["cloud_error"]["rms_m"],
        "dims_mm": {d["name"]: d["error_m"] * 1e3 for d in measured["dimensions"]},
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bin", default=str(ROOT / "target/release/scantwin"))
    parser.add_argument("--seeds", default="1,2,3")
    parser.add_argument("--out", default=str(ROOT / "out/lidar-model-comparison"))
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    out = pathlib.Path(args.out)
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
        dims = " / ".join(f"{e:+.1f}" for e in r["dims_mm"].values())
        print(f"| {name} | {seed} | {angles} | {sigmas} | {r['cloud_rms_m'] * 1e3:.1f} | {dims} |")
    print()
    print("| sampling | mean abs α β γ error (mrad) | mean cloud RMS (mm) | mean abs L1 / L2 / L3 (mm) |")
    print("| --- | --- | --- | --- |")
    for name in SAMPLINGS:
        rows = [results[(name, s)] for s in seeds]
        angles = " ".join(f"{statistics.mean(abs(r['error_mrad'][k]) for r in rows):.2f}"
                          for k in range(3))
        cloud = statistics.mean(r["cloud_rms_m"] for r in rows) * 1e3
        dims = " / ".join(f"{statistics.mean(abs(r['dims_mm'][d]) for r in rows):.1f}"
                          for d in rows[0]["dims_mm"])
        print(f"| {name} | {angles} | {cloud:.1f} | {dims} |")


if __name__ == "__main__":
    main()
