#!/usr/bin/env python3
"""Replay raw X4 captures on a pseudo-terminal into `scantwin record` and check that every
non-zero sample of every complete revolution is in the recording's `/scan/points`.

    scripts/x4-replay.py [--bin target/release/scantwin] CAPTURE...

Each CAPTURE is the byte stream an X4 sent after the start-scan command (for example
`scan1.data`, `scan2.data`, `scan3.data` of github.com/deepakkamesh/ydlidar, which
states no licence, so they are not in this repository). Per capture: a pty pair plays
the device (it answers nothing, as many X4 units, and on the host's start-scan
command `A5 60` sends the capture at the wire's 12800 bytes a second), `record
--lidar` records it, and the recording's `/scan/points` (decoded with
`mcap-ros2-support`) is matched with the capture's revolutions as
`scripts/x4-captures.py` decodes them: a complete revolution is in the recording when
one scan holds its non-zero ranges, in order, each within the wire's ¼ mm. Prints one
line per capture; exit code 1 if a revolution is missing. Needs the interop venv
(`scripts/setup-python.sh`) for `mcap` and `mcap-ros2-support`.
"""

import argparse
import importlib.util
import math
import os
import pathlib
import select
import signal
import subprocess
import sys
import tempfile
import threading
import time
import tty

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

ROOT = pathlib.Path(__file__).resolve().parent.parent
WIRE_BYTES_PER_S = 12800.0


def captures_module():
    spec = importlib.util.spec_from_file_location("x4_captures", ROOT / "scripts/x4-captures.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def play(master, capture, done):
    """The device: wait for `A5 60`, then send the capture at the wire's rate."""
    seen = b""
    while b"\xa5\x60" not in seen:
        ready, _, _ = select.select([master], [], [], 0.1)
        if done.is_set():
            return
        if ready:
            seen = (seen + os.read(master, 1024))[-64:]
    chunk = 256
    start = time.monotonic()
    for k in range(0, len(capture), chunk):
        due = start + k / WIRE_BYTES_PER_S
        time.sleep(max(0.0, due - time.monotonic()))
        os.write(master, capture[k : k + chunk])
    done.set()


def recorded_scans(path):
    scans = []
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(topics=["/scan/points"]):
            step = msg.point_step
            offsets = {f.name: f.offset for f in msg.fields}
            data = bytes(msg.data)
            ranges = []
            for k in range(msg.width * msg.height):
                at = k * step + offsets["range"]
                (r,) = __import__("struct").unpack_from("<f", data, at)
                if not math.isnan(r):
                    ranges.append(r)
            scans.append(ranges)
    return scans


def capture_revolutions(module, capture):
    packets, _ = module.decode(capture)
    out = []
    for a, b, complete in module.revolutions(packets):
        if not complete:
            continue
        ranges = [s / 4000.0 for p in packets[a:b] for s in p["samples"] if s != 0]
        out.append(ranges)
    return out


def matches(want, got):
    return len(want) == len(got) and all(abs(w - g) <= 0.000_125 for w, g in zip(want, got))


def one(binary, module, path):
    capture = pathlib.Path(path).read_bytes()
    with tempfile.TemporaryDirectory() as tmp:
        master, slave = os.openpty()
        tty.setraw(slave)
        link = pathlib.Path(tmp) / "lidar"
        link.symlink_to(os.ttyname(slave))
        out = pathlib.Path(tmp) / "rec.mcap"
        done = threading.Event()
        device = threading.Thread(target=play, args=(master, capture, done), daemon=True)
        device.start()
        record = subprocess.Popen(
            [binary, "record", "--lidar", str(link), "--out", str(out)],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        )
        seconds = len(capture) / WIRE_BYTES_PER_S + 10.0
        done.wait(timeout=seconds)
        time.sleep(1.0)
        record.send_signal(signal.SIGINT)
        log = record.communicate(timeout=30)[0].decode()
        done.set()
        os.close(master)
        os.close(slave)
        if record.returncode != 0:
            raise SystemExit(f"record failed on {path}:\n{log}")
        scans = recorded_scans(out)
    revolutions = capture_revolutions(module, capture)
    # The first complete revolution may have been sent before `record` took packets;
    # every later one must be there, in order.
    missing = [k for k, rev in enumerate(revolutions) if not any(matches(rev, s) for s in scans)]
    samples = sum(len(r) for r in revolutions)
    print(f"{pathlib.Path(path).name}: {len(revolutions)} complete revolutions, {samples} "
          f"non-zero samples; {len(scans)} scans recorded; revolutions missing: "
          f"{missing if missing else 'none'}")
    return not missing


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bin", default=str(ROOT / "target/release/scantwin"))
    parser.add_argument("captures", nargs="+")
    args = parser.parse_args()
    module = captures_module()
    ok = all([one(args.bin, module, c) for c in args.captures])
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
