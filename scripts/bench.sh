#!/usr/bin/env bash
# The benchmark command: builds octobatch (Release) and runs octobatch_bench, which times
# Debian's OctoMap and every octobatch method in one process on the same scans (the corridor set,
# generated on first use into the build directory, scan.dat and spherical_scan.graph) and prints
# the tables with every figure as a ratio to OctoMap. Arguments go to octobatch_bench (see
# `--help`); raw numbers are written to build/bench.csv.
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo"
source scripts/setup.sh

build=${OCTOBATCH_BUILD_DIR:-$repo/build}
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j "$(nproc)" --target octobatch_bench
cd "$build"
./cpp_tests/bench/octobatch_bench --graph "$build/corridor.graph" --csv "$build/bench.csv" "$@" 2> >(grep -v -e '^Writing\|^writing\|^Reading\|^reading\|^done' >&2)
