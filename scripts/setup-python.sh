#!/usr/bin/env bash
# Creates .venv at the repository root with the pinned Python readers of
# scripts/interop/requirements.txt (mcap, mcap-ros2-support, plyfile, laspy + lazrs, numpy,
# open3d-cpu, rosbags), which the interop tests (tests/interop_*.rs) run. Idempotent and
# quiet: does nothing when every pin is already installed. PYTHON selects the interpreter
# that creates the venv. Open3D's wheel links libusb-1.0, which a minimal Debian lacks:
# it is installed with apt-get when missing (as root; otherwise the script says what to
# install).
set -euo pipefail
cd "$(dirname "$0")/.."
requirements=scripts/interop/requirements.txt
venv_python=.venv/bin/python

if ! "$venv_python" -c 'import sys' 2>/dev/null; then
  rm -rf .venv
  "${PYTHON:-python3}" -m venv .venv
fi

# Exit 0 when every `name==version` line of the requirements is installed.
satisfied() {
  "$venv_python" - "$requirements" <<'PY'
import sys
from importlib.metadata import PackageNotFoundError, version

for line in open(sys.argv[1]):
    line = line.split("#", 1)[0].strip()
    if not line:
        continue
    name, _, want = line.partition("==")
    try:
        if version(name) != want:
            sys.exit(1)
    except PackageNotFoundError:
        sys.exit(1)
PY
}

if ! satisfied; then
  "$venv_python" -m pip install --quiet --disable-pip-version-check -r "$requirements"
  satisfied || { echo "setup-python.sh: $requirements not satisfied after pip install" >&2; exit 1; }
fi

# Open3D's native module needs libusb-1.0.so.0 (Debian: libusb-1.0-0).
if ! "$venv_python" -c 'import open3d' 2>/dev/null; then
  if ! ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0'; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
      export DEBIAN_FRONTEND=noninteractive
      apt-get install -y -qq libusb-1.0-0 >/dev/null 2>&1 ||
        { apt-get update -qq >/dev/null && apt-get install -y -qq libusb-1.0-0 >/dev/null; }
    else
      echo "setup-python.sh: open3d needs libusb-1.0.so.0: install libusb-1.0-0" >&2
      exit 1
    fi
  fi
  "$venv_python" -c 'import open3d' >/dev/null ||
    { echo "setup-python.sh: open3d does not import" >&2; exit 1; }
fi
