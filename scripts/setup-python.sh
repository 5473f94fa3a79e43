#!/usr/bin/env bash
# Creates .venv at the repository root with the pinned Python readers of
# scripts/interop/requirements.txt (mcap, mcap-ros2-support, plyfile, laspy + lazrs, numpy), which the
# interop tests (tests/interop_*.rs) run. Idempotent and quiet: does nothing when every
# pin is already installed. PYTHON selects the interpreter that creates the venv.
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
