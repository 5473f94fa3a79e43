#!/usr/bin/env python3
"""Capture the simulated X4's serial bytes as a real X4's are captured, for
`scripts/x4-captures.py` to measure beside the real captures.

    scripts/x4-emulated-capture.py [--bin target/release/scantwin] [--seconds 12] [--out FILE]

Starts `scantwin emulate` on a still robot in the lab (the built-in `lab` scene with its
plan replaced by a wait), the reference robot with its lidar sampled as the device
samples (`sampling = "device"`) at the calm capture's rate (`scan_rate_hz = 8.36`, 598
samples a revolution at 5 kHz), opens the lidar's pseudo-terminal, sends the X4's start-scan
command (`A5 60`) and writes every byte read for `--seconds` to FILE
(default `out/x4-emulated.data`): the scan reply header, then packets, as the device
sends them. Standard library only.

    scripts/x4-captures.py out/x4-emulated.data scan1.data scan2.data scan3.data
"""

import argparse
import os
import pathlib
import re
import select
import subprocess
import tempfile
import termios
import time
import tty

ROOT = pathlib.Path(__file__).resolve().parent.parent
# The reference robot, its lidar sampled as the device samples at 8.36 Hz.
ROBOT = (ROOT / "tests/fixtures/robots/reference.toml").read_text() + (
    'sampling = "device"\nscan_rate_hz = 8.36\n'
)


def still_lab(seconds):
    text = (ROOT / "scenes/builtin/lab.toml").read_text()
    plan = f'plan = [\n  {{ kind = "wait", duration_s = {seconds + 30.0} }},\n]\n'
    text = re.sub(r"plan = \[.*?\n\]\n", plan, text, flags=re.S)
    return text.replace('name = "lab"', 'name = "still-lab"')


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bin", default=str(ROOT / "target/release/scantwin"))
    parser.add_argument("--seconds", type=float, default=12.0)
    parser.add_argument("--out", default=str(ROOT / "out/x4-emulated.data"))
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        scene = pathlib.Path(tmp) / "still-lab.toml"
        scene.write_text(still_lab(args.seconds))
        robot = pathlib.Path(tmp) / "x4.toml"
        robot.write_text(ROBOT)
        link = pathlib.Path(tmp) / "lidar"
        emulator = subprocess.Popen(
            [args.bin, "emulate", "--scene", str(scene), "--robot", str(robot),
             "--lidar-pty", str(link)],
            stdout=subprocess.DEVNULL,
        )
        try:
            deadline = time.monotonic() + 30.0
            while not link.exists():
                if emulator.poll() is not None or time.monotonic() > deadline:
                    raise SystemExit("the emulator did not create its pty")
                time.sleep(0.05)
            fd = os.open(link, os.O_RDWR | os.O_NOCTTY)
            tty.setraw(fd)
            termios.tcflush(fd, termios.TCIOFLUSH)
            os.write(fd, bytes([0xA5, 0x60]))
            data = bytearray()
            end = time.monotonic() + args.seconds
            while (left := end - time.monotonic()) > 0:
                ready, _, _ = select.select([fd], [], [], min(left, 0.2))
                if ready:
                    data += os.read(fd, 65536)
            os.write(fd, bytes([0xA5, 0x65]))
            os.close(fd)
        finally:
            emulator.terminate()
            emulator.wait(timeout=10)
    out = pathlib.Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_bytes(bytes(data))
    print(f"{len(data)} bytes in {args.seconds:g} s to {out}")


if __name__ == "__main__":
    main()
