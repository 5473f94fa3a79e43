#!/usr/bin/env python3
"""Three robots through simulate, calibrate, map and measure on the built-in rooms.

The reference robot, the TurtleBot3-Burger-like URDF and the large base of
tests/fixtures/robots/ each simulate the `calibration-wide` circle and the `lab` loop
with the same seeds, the paper's mount error and 2 % slip; `calibrate` solves the mount
from the circle, `map` maps the lab with it, `measure` measures the room. Printed per
robot and seed: the calibration's errors in reported σ, the cloud RMS and the L1/L2/L3
errors; a robot passes when every angle is within 3 σ and each of L1/L2/L3 is within
1.5 × the reference's error on the same room and seed, or 2 mm, whichever is larger.

    scripts/robot-acceptance.py [--bin target/release/scantwin] [--seeds 1,2] [--out DIR]

Exit code 1 when a robot fails.
"""

import argparse
import json
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
ROBOTS = [
    ("reference", ROOT / "tests/fixtures/robots/reference.toml"),
    ("turtlebot3-like", ROOT / "tests/fixtures/robots/turtlebot3-like.urdf"),
    ("large-base", ROOT / "tests/fixtures/robots/large-base.toml"),
]
MOUNT_ERROR = "-0.0058,0.0126,0.0355"
SLIP = "0.02"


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
    dims = {d["name"]: d.get("error_m") for d in measured["dimensions"]}
    return {
        "error_mrad": [e * 1e3 for e in cal["truth"]["error_rad"]],
        "error_sigmas": cal["truth"]["error_sigmas"],
        "cloud_rms_m": cloud["cloud_error"]["rms_m"],
        "dims_m": dims,
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bin", default=str(ROOT / "target/release/scantwin"))
    parser.add_argument("--seeds", default="1,2")
    parser.add_argument("--out", default=str(ROOT / "out/robot-acceptance"))
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    results = {}
    for name, robot in ROBOTS:
        for seed in seeds:
            results[(name, seed)] = one(args.bin, robot, seed,
                                        pathlib.Path(args.out) / name / str(seed))
    failed = False
    print(f"{'robot':<16} {'seed':>4}  {'α β γ error (mrad)':<22} {'in σ':<18} "
          f"{'cloud RMS':>9}  L1 / L2 / L3 error (mm)  verdict")
    for (name, seed), r in results.items():
        ref = results[("reference", seed)]
        ok = all(abs(s) <= 3.0 for s in r["error_sigmas"])
        for dim, err in r["dims_m"].items():
            ref_err = ref["dims_m"].get(dim)
            if err is None or ref_err is None:
                ok = False
                continue
            ok &= abs(err) <= max(1.5 * abs(ref_err), 0.002)
        failed |= not ok
        angles = " ".join(f"{e:+.2f}" for e in r["error_mrad"])
        sigmas = " ".join(f"{s:+.1f}" for s in r["error_sigmas"])
        dims = " / ".join("-" if e is None else f"{e * 1e3:+.1f}" for e in r["dims_m"].values())
        print(f"{name:<16} {seed:>4}  {angles:<22} {sigmas:<18} {r['cloud_rms_m']:>8.4f}m"
              f"  {dims:<24} {'pass' if ok else 'FAIL'}")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
