#!/usr/bin/env bash
# The dependency rule of ARCHITECTURE.md, enforced: core stays pure, sim and hw never
# depend on each other, physics types stay inside sim. Fails (exit 1) naming the crate
# and the forbidden dependency.
set -euo pipefail
cd "$(dirname "$0")/.."

status=0
forbid() { # forbid PACKAGE CRATE...
  local package=$1
  shift
  local tree
  tree=$(cargo tree -p "$package" -e normal --prefix none --format '{p}' 2>/dev/null | awk '{print $1 "@" substr($2, 2)}' | sort -u)
  for crate in "$@"; do
    for spec in $(grep "^$crate@" <<<"$tree"); do
      echo "dependency rule broken: $package depends on $spec (normal dependencies):" >&2
      cargo tree -p "$package" -e normal -i "$spec" >&2 || true
      status=1
    done
  done
}

forbid scantwin-core rapier3d parry3d glam serialport rerun tokio scantwin-sim scantwin-hw scantwin-scenes
forbid scantwin-scenes rapier3d parry3d serialport rerun tokio scantwin-sim scantwin-hw
forbid scantwin-sim serialport rerun tokio scantwin-hw
forbid scantwin-hw rapier3d parry3d glam rerun tokio scantwin-sim scantwin-scenes

if [ "$status" -eq 0 ]; then
  echo "dependency rule holds: core pure; sim and hw independent"
fi
exit "$status"
