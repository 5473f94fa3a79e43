#!/usr/bin/env bash
# scantwin's ray casts against Open3D's Embree on the same mesh and the same rays, one
# thread each, side by side in one run: random rays, then the simulator's scan fans.
# Usage: scripts/bench-rays.sh [TRIANGLES] [RAYS]   (defaults 200000 and 2000000)
# Needs .venv with open3d-cpu (scripts/setup-python.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
triangles=${1:-200000}
rays=${2:-2000000}
python=${SCANTWIN_PYTHON:-.venv/bin/python}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cargo build --release --quiet
bin=target/release/scantwin
"$python" scripts/bench/open3d_rays.py write-scene "$work/mesh.obj" "$work/random.bin" \
    --triangles "$triangles" --rays "$rays"
"$bin" bench rays --mesh "$work/mesh.obj" --fan --count "$rays" --write-rays "$work/fan.bin" >/dev/null
for kind in random fan; do
    ours=$("$bin" bench rays --mesh "$work/mesh.obj" --rays "$work/$kind.bin")
    theirs=$("$python" scripts/bench/open3d_rays.py cast "$work/mesh.obj" "$work/$kind.bin")
    echo "scantwin: $ours"
    echo "open3d:   $theirs"
    rate() { grep -o '[0-9.]* M rays/s' <<<"$1" | cut -d' ' -f1; }
    awk -v a="$(rate "$ours")" -v b="$(rate "$theirs")" -v k="$kind" \
        'BEGIN { printf "%s rays: scantwin / Embree = %.2f\n\n", k, a / b }'
done
