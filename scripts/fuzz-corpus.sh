#!/usr/bin/env bash
# Makes the seed corpora of the fuzz targets, fuzz/corpus/<target>/, from Debian's OctoMap data
# (liboctomap-dev's examples: geb079.bt, scan.dat.bz2, spherical_scan.graph) with
# fuzz/examples/make_corpus.rs: slices of the real files, files the library writes from them and
# inputs built by hand, a few kilobytes each (about 60 KB in all). Same output on every run.
#
# The corpus is not committed (fuzz/corpus/ is in .gitignore): it is made again in a second from
# the Debian package that the build installs anyway, and fuzzing adds the inputs it finds to the
# same directories, which would otherwise show up as changes to the repository. Inputs of bugs
# that fuzzing found are kept, in git, in fuzz/regressions/<target>/.
#
# Usage: bash scripts/fuzz-corpus.sh [output directory, default fuzz/corpus]
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo"
out=${1:-$repo/fuzz/corpus}
cargo run --quiet --manifest-path fuzz/Cargo.toml --release --no-default-features \
  --example make_corpus -- "$out"
