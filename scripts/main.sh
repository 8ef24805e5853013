#!/usr/bin/env bash
# The main job: builds octobatch (Release) and runs examples/insert_scan on Debian's real laser
# scan (scan.dat.bz2 from liboctomap-dev): it inserts the scan into an octomap::OcTree with
# OcTree::insertPointCloud and with octobatch's drop-in insertPointCloud, checks that the trees
# are identical, writes build/scan.bt and prints both times and their ratio.
# Installs missing apt packages first (scripts/setup.sh). Arguments go to insert_scan:
#   [scan.dat[.bz2]] [resolution] [output.bt] [threads]
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo"
source scripts/setup.sh

build=${OCTOBATCH_BUILD_DIR:-$repo/build}
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release -DOCTOBATCH_BUILD_TESTS=OFF >/dev/null
cmake --build "$build" -j "$(nproc)" --target insert_scan
if [[ $# -eq 0 ]]; then
  set -- /usr/share/doc/liboctomap-dev/examples/data/scan.dat.bz2 0.1 "$build/scan.bt"
fi
"$build/examples/insert_scan" "$@"
