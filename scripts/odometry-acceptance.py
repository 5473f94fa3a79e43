#!/usr/bin/env python3
"""The odometry calibration's acceptance: the robot of
tests/fixtures/robots/miscalibrated-wheels.toml (true r_L −1.5 %, r_R +0.8 %, b +2 % off
the nominal), slip 0, the paper's mount error.

Per seed: `simulate` the `calibration-wide` drive, `calibrate` it (mount and odometry
intrinsics), then `simulate` every built-in room with the same seed (the same physical
robot: the simulator's per-run encoder scale errors are drawn from the seed) and `map`
it three ways: with the calibration (intrinsics applied, the fixed-scale EKF by
default), with the calibration and `--fusion ekf`, and with the mount alone (CAL.toml
without `[odometry]`, `--fusion ekf`: the map before odometry calibration); `measure`
gives the L1 error. Printed: injected (the `[truth]` radii times the run's encoder
scale error, the wheels' true advance per encoder radian), estimated and σ of each
parameter, the mount angles' errors, and per room the trajectory RMS and |L1 error|.

    scripts/odometry-acceptance.py [--bin target/release/scantwin] [--seeds 1,2,3] [--out DIR]

Exit code 1 when an acceptance bound fails (r within 0.1 %, b within 0.2 %, the
calibrated fixed-scale map not worse than --fusion ekf on trajectory RMS and |L1|).
"""

import argparse
import json
import pathlib
import re
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
ROBOT = ROOT / "tests/fixtures/robots/miscalibrated-wheels.toml"
TRUTH = {"r_L": 0.034475, "r_R": 0.03528, "b": 0.204}
MOUNT_ERROR = "-0.0058,0.0126,0.0355"
ROOMS = ["lab", "corridor", "example", "stairwell", "tilted", "ramp"]


def run(binary, *args):
    return subprocess.run([binary, *map(str, args)], check=True, capture_output=True,
                          text=True).stdout


def mapped(binary, out, room, name, cal, *extra):
    report = out / f"{room}-{name}.json"
    cloud = out / f"{room}-{name}.ply"
    # The calibration's effect on the estimator: its trajectory as it is.
    run(binary, "map", out / room / "recording.mcap", "--no-refine", "--calibration", cal,
        *extra, "--out", cloud, "--report", report)
    measure = out / f"{room}-{name}-measure.json"
    run(binary, "measure", cloud, "--truth", out / room / "truth.json", "--report", measure)
    m = json.loads(report.read_text())
    dims = {d["name"]: d.get("error_m") for d in json.loads(measure.read_text())["dimensions"]}
    l1 = dims.get("L1")
    return m["trajectory_error"]["rms_position_m"], None if l1 is None else abs(l1)


def one(binary, seed, out):
    out.mkdir(parents=True, exist_ok=True)
    common = ["--robot", ROBOT, "--seed", seed, f"--mount-error={MOUNT_ERROR}"]
    sim = run(binary, "simulate", "--scene", "calibration-wide", "--out", out / "circle", *common)
    e = [float(v) / 100 for v in
         re.search(r"left ([-+0-9.]+) %, right ([-+0-9.]+) %", sim).groups()]
    run(binary, "calibrate", out / "circle/recording.mcap", "--out", out / "cal.toml",
        "--report", out / "cal.json")
    cal = json.loads((out / "cal.json").read_text())
    odo = cal["odometry"]
    if odo is None:
        print(f"seed {seed}: odometry not calibrated: {cal.get('odometry_refused')}")
        return False
    injected = {"r_L": TRUTH["r_L"] * (1 + e[0]), "r_R": TRUTH["r_R"] * (1 + e[1]),
                "b": TRUTH["b"]}
    estimated = {"r_L": odo["wheel_radius_left_m"], "r_R": odo["wheel_radius_right_m"],
                 "b": odo["wheel_separation_m"]}
    sigma = {"r_L": odo["wheel_radius_left_sigma_m"], "r_R": odo["wheel_radius_right_sigma_m"],
             "b": odo["wheel_separation_sigma_m"]}
    ok = True
    print(f"seed {seed}: encoder scale errors {e[0]:+.4%} / {e[1]:+.4%}")
    print("  param   injected (m)   estimated (m)   σ (m)     error     from true poses (m)")
    for k, name in enumerate(["r_L", "r_R", "b"]):
        err = estimated[name] / injected[name] - 1
        bound = 0.002 if name == "b" else 0.001
        ok &= abs(err) <= bound
        true_poses = (odo.get("from_true_poses") or [float("nan")] * 3)[k]
        print(f"  {name:<6} {injected[name]:.6f}       {estimated[name]:.6f}        "
              f"{sigma[name]:.1e}   {err:+.3%}   {true_poses:.6f}")
    print("  mount error (mrad): " + ", ".join(
        f"{n} {v * 1e3:+.2f} ({s:+.1f} σ)" for n, v, s in
        zip("αβγ", cal["truth"]["error_rad"], cal["truth"]["error_sigmas"])))
    mount_only = out / "cal-mount-only.toml"
    text = (out / "cal.toml").read_text()
    mount_only.write_text(text.split("[odometry]")[0])
    print("  room        fixed-scale (calibrated)   ekf (calibrated)   ekf (mount only)")
    print("              RMS m    |L1| mm           RMS m   |L1| mm    RMS m   |L1| mm")
    for room in ROOMS:
        run(binary, "simulate", "--scene", room, "--out", out / room, *common)
        rows = [mapped(binary, out, room, "fixed", out / "cal.toml"),
                mapped(binary, out, room, "ekf", out / "cal.toml", "--fusion", "ekf"),
                mapped(binary, out, room, "mount", mount_only, "--fusion", "ekf")]
        fmt = lambda r: f"{r[0]:.4f}   {'–' if r[1] is None else f'{r[1] * 1e3:6.1f}'}"
        better = rows[0][0] <= rows[1][0] and (
            rows[0][1] is None or rows[1][1] is None or rows[0][1] <= rows[1][1] + 0.002)
        ok &= better
        print(f"  {room:<11} {fmt(rows[0])}          {fmt(rows[1])}   {fmt(rows[2])}"
              f"{'' if better else '   ← not better'}")
    return ok


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bin", default=str(ROOT / "target/release/scantwin"))
    parser.add_argument("--seeds", default="1,2,3")
    parser.add_argument("--out", default="odometry-acceptance")
    args = parser.parse_args()
    ok = True
    for seed in args.seeds.split(","):
        ok &= one(args.bin, seed, pathlib.Path(args.out) / f"seed{seed}")
    print("PASS" if ok else "FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
