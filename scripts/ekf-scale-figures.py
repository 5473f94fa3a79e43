#!/usr/bin/env python3
"""The figures the EKF's odometry scale moves, for one `scantwin` binary.

Each scene is simulated with default noise, 2 % slip and one seed, mapped with the
default `map` and measured:

- `ramp` against the same loop on a level floor (the ramp scene without its ramp):
  cloud RMS against the true hits and the trajectory's largest height error, without
  and with the mount calibrated on the `calibration` circle;
- `lab` against `tilted` (the lab with its floor 5 mrad out of level): L1, L2, L3
  errors and the measured floor tilt, calibrated as above;
- `calibration` and `calibration-wide` with the paper's mount error: the calibrated
  angles' errors in mrad and in their reported σ.

    scripts/ekf-scale-figures.py [--bin target/release/scantwin] [--seed 3] [--out DIR]

Run it with two binaries (before and after a change) to set the figures side by side.
"""

import argparse
import json
import pathlib
import re
import subprocess
import tempfile

ROOT = pathlib.Path(__file__).resolve().parent.parent
MOUNT_ERROR = "-0.0058,0.0126,0.0355"
SLIP = "0.02"


def run(binary, *args):
    subprocess.run([binary, *map(str, args)], check=True, stdout=subprocess.DEVNULL)


def level_ramp(out):
    """The ramp scene without its ramp: the same loop on a level floor."""
    text = (ROOT / "scenes/builtin/ramp.toml").read_text()
    text = re.sub(r"\[\[ramp\]\].*?(?=\n\[robot\])", "", text, flags=re.S)
    text = text.replace('name = "ramp"', 'name = "ramp-level"', 1)
    path = out / "ramp-level.toml"
    path.write_text(text)
    return path


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bin", default=str(ROOT / "target/release/scantwin"))
    parser.add_argument("--seed", default="3")
    parser.add_argument("--out")
    args = parser.parse_args()
    out = pathlib.Path(args.out or tempfile.mkdtemp(prefix="ekf-scale-"))
    out.mkdir(parents=True, exist_ok=True)
    binary, seed = args.bin, args.seed
    common = ["--seed", seed, "--slip", SLIP]

    # The calibrations.
    for scene in ["calibration", "calibration-wide"]:
        run(binary, "simulate", "--scene", scene, "--out", out / scene, *common,
            f"--mount-error={MOUNT_ERROR}")
        run(binary, "calibrate", out / scene / "recording.mcap", "--out", out / f"{scene}.toml",
            "--report", out / f"{scene}.json")
        truth = json.loads((out / f"{scene}.json").read_text())["truth"]
        mrad = " ".join(f"{e * 1e3:+.2f}" for e in truth["error_rad"])
        sigmas = " ".join(f"{e:+.2f}" for e in truth["error_sigmas"])
        print(f"{scene}: angle errors {mrad} mrad ({sigmas} σ)")
    # The level-floor mount calibration of the plain circle, for the maps (no injected
    # mount error in the mapped scenes: the calibration then only adds its own error and
    # the chassis' resting attitude).
    run(binary, "simulate", "--scene", "calibration", "--out", out / "circle", *common)
    run(binary, "calibrate", out / "circle/recording.mcap", "--out", out / "cal.toml",
        "--report", out / "cal.json")

    def mapped(scene_arg, name, calibrated):
        sim = out / name
        if not (sim / "recording.mcap").exists():
            run(binary, "simulate", "--scene", scene_arg, "--out", sim, *common)
        tag = "cal" if calibrated else "nocal"
        extra = ["--calibration", out / "cal.toml"] if calibrated else []
        report = out / f"{name}-{tag}.json"
        # The estimator's own figures: the maps use its trajectory as it is.
        run(binary, "map", sim / "recording.mcap", "--no-refine", "--out",
            out / f"{name}-{tag}.ply", "--report", report, *extra)
        m = json.loads(report.read_text())
        measured = out / f"{name}-{tag}-measure.json"
        run(binary, "measure", out / f"{name}-{tag}.ply", "--truth", sim / "truth.json",
            "--report", measured)
        return m, json.loads(measured.read_text())

    for calibrated in [False, True]:
        tag = "with CAL" if calibrated else "without CAL"
        rows = {}
        for scene_arg, name in [("ramp", "ramp"), (level_ramp(out), "ramp-level"),
                                ("lab", "lab"), ("tilted", "tilted")]:
            m, measured = mapped(scene_arg, name, calibrated)
            dims = {d["name"]: d.get("error_m") for d in measured["dimensions"]}
            tilt = (measured.get("floor") or {}).get("tilt_rad")
            rows[name] = (m, dims, tilt)
            ls = " ".join(
                f"{k} {v * 1e3:+.1f}" if v is not None else f"{k} -" for k, v in dims.items()
            )
            print(
                f"{name} ({tag}): cloud RMS {m['cloud_error']['rms_m']:.4f} m, "
                f"trajectory RMS {m['trajectory_error']['rms_position_m']:.4f} m, "
                f"max |z| error {m['trajectory_error']['max_z_m'] * 1e3:.1f} mm; {ls} mm"
                + (f"; floor tilt {tilt * 1e3:.2f} mrad" if tilt is not None else "")
            )
        ratio = rows["ramp"][0]["cloud_error"]["rms_m"] / rows["ramp-level"][0]["cloud_error"]["rms_m"]
        print(f"ramp / level cloud RMS ({tag}): {ratio:.2f}")
        for name in ["L1", "L2", "L3"]:
            lab, tilted = rows["lab"][1].get(name), rows["tilted"][1].get(name)
            if lab is not None and tilted is not None:
                print(f"tilted {name} |error| {abs(tilted) * 1e3:.1f} mm against the lab's "
                      f"{abs(lab) * 1e3:.1f} mm + 1 ({tag})")
    print(f"outputs in {out}")


if __name__ == "__main__":
    main()
