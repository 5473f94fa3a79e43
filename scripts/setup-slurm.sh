#!/usr/bin/env bash
# Installs Debian's Slurm and MUNGE packages (munge, slurmctld, slurmd, slurm-client) that
# the cluster test (tests/slurm.rs) starts a single-node cluster from. Idempotent and
# quiet: does nothing when every package is installed. Needs root (CI runs as root) and
# apt-get; fails with one line saying so otherwise. The packages' own services are not
# started: the test starts its daemons itself, with a configuration in a temporary
# directory.
set -euo pipefail
packages=(munge slurmctld slurmd slurm-client)

installed() {
  for p in "${packages[@]}"; do
    [ "$(dpkg-query -W -f='${db:Status-Status}' "$p" 2>/dev/null)" = installed ] || return 1
  done
}

installed && exit 0
command -v apt-get >/dev/null || { echo "setup-slurm.sh: apt-get not found: install ${packages[*]} by hand" >&2; exit 1; }
[ "$(id -u)" = 0 ] || { echo "setup-slurm.sh: installing ${packages[*]} needs root" >&2; exit 1; }

# Keep the packages' init scripts from starting their daemons during the install.
policy=/usr/sbin/policy-rc.d
if [ ! -e "$policy" ]; then
  printf '#!/bin/sh\nexit 101\n' >"$policy"
  chmod 755 "$policy"
  trap 'rm -f "$policy"' EXIT
fi
export DEBIAN_FRONTEND=noninteractive
log=$(mktemp)
if ! { apt-get update -qq && apt-get install -y -qq --no-install-recommends "${packages[@]}"; } >"$log" 2>&1; then
  cat "$log" >&2
  rm -f "$log"
  echo "setup-slurm.sh: apt-get could not install ${packages[*]}" >&2
  exit 1
fi
rm -f "$log"
installed || { echo "setup-slurm.sh: ${packages[*]} not installed after apt-get" >&2; exit 1; }
