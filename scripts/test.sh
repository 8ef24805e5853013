#!/usr/bin/env bash
# Runs every test of octobatch, in order, stopping at the first failure:
#   1. cargo fmt --check
#   2. cargo clippy --workspace --all-targets --all-features -- -D warnings, and cargo doc
#      --no-deps --workspace without warnings
#   3. cargo test in the `ci` profile of Cargo.toml: optimised, with the checks of a debug build
#      (overflow checks, debug_assert!s) on, without LTO
#   4. CMake Release build (C/C++ tests, examples) + ctest, including the consumer test of the
#      installed package, against the crate built in the `ci` profile of step 3
#   5. the Rust ScanGraph reader on the corridor set that ctest generated with OctoMap (the Rust
#      tests that need it, which a plain cargo test ignores)
#   6. the scalar path that CPUs without AVX2 run (OCTOBATCH_SCALAR=1): the methods' Rust tests
#      and the C++ batch exactness test against OctoMap
#   7. CMake AddressSanitizer + UndefinedBehaviorSanitizer build (-O1 -g1) + ctest, against
#      the library in the release profile that users build (LTO)
#   8. the Debian packages (scripts/deb.sh) of step 4's library and tool: cpack, lintian, apt-get
#      install, the consumer test against /usr with CMake and pkg-config, apt-get remove
#      (installing needs root)
#   9. the Rust tests under ThreadSanitizer, AddressSanitizer and Miri (scripts/sanitizers.sh)
#  10. the fuzz targets: their corpora replayed on stable, then each target fuzzed for
#      FUZZ_SECONDS (default 60; scripts/fuzz.sh)
# Steps 9 and 10 need nightly Rust (and its rust-src and miri components, and cargo-fuzz, which
# scripts/fuzz.sh installs); where a tool is missing they print a SKIPPED line for what they
# cannot run.
# and prints how long each stage took, and how many tests skipped a part for missing data or tools
# (under CI=true such a test fails instead). The CMake builds live in $OCTOBATCH_BUILD_ROOT (default
# build-ci/) and share one release build of the crate in cargo's target dir.
# Environment: OCTOBATCH_BUILD_ROOT, JOBS (default: the number of cores), CARGO_TARGET_DIR.
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo"
source scripts/setup.sh test

jobs=${JOBS:-$(nproc)}
build_root=${OCTOBATCH_BUILD_ROOT:-$repo/build-ci}
target_dir=${CARGO_TARGET_DIR:-$repo/target}
# Tests that skip a part for missing data or tools append a line here (tests/common/mod.rs,
# cpp_tests/common.hpp); the summary counts them.
export OCTOBATCH_SKIP_LOG=${OCTOBATCH_SKIP_LOG:-$build_root/skipped.txt}
mkdir -p "$(dirname "$OCTOBATCH_SKIP_LOG")" && : >"$OCTOBATCH_SKIP_LOG"

timings=()
current=""
total_start=$SECONDS
summary() {
  local rc=$?
  echo
  if ((rc == 0)); then
    echo "=== all tests passed"
  else
    echo "=== FAILED in: $current (exit code $rc)"
  fi
  ((${#timings[@]})) && printf '%s\n' "${timings[@]}"
  printf '%-40s %4ds\n' "total" $((SECONDS - total_start))
  local skips=${OCTOBATCH_SKIP_LOG:-}
  if [[ -n $skips && -f $skips ]]; then
    echo "=== skipped for missing data or tools: $(grep -c '^SKIPPED:' "$skips") (CI=true fails a test whose data is missing)"
    grep '^SKIPPED:' "$skips" || true
  fi
}
trap summary EXIT

# stage <name> <command>...: runs one stage and records how long it took.
stage() {
  current=$1
  shift
  echo
  echo "=== $current"
  local start=$SECONDS
  "$@"
  timings+=("$(printf '%-40s %4ds' "$current" $((SECONDS - start)))")
}

# cmake_build_and_test <build dir> <cmake options>...: configure, build, ctest.
cmake_build_and_test() {
  local dir=$1
  shift
  cmake -S . -B "$dir" -DOCTOBATCH_CARGO_TARGET_DIR="$target_dir" "$@"
  cmake --build "$dir" -j "$jobs"
  ctest --test-dir "$dir" --output-on-failure -j "$jobs"
}

stage "cargo fmt --check" cargo fmt --check
stage "cargo clippy" cargo clippy --workspace --all-targets --all-features -- -D warnings
stage "cargo doc" env RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --workspace
# One build for the Rust tests that is both fast to run and checked as a debug build is (the
# `ci` profile); the release profile's LTO is for the CMake build of the library.
# The workspace's default features, which the CMake build of stage 4 builds too: cargo writes a
# cdylib to one path whatever its features, so a different set here would make every later
# stage compile the library again. The optional features' own tests (nalgebra's conversions of
# Pose, in scan::) are unit tests of the library (--lib), which do not touch that build.
rust_tests() {
  cargo test --profile ci --workspace
  cargo test --profile ci -p octobatch --lib --all-features -- scan::
}
stage "cargo test --profile ci" rust_tests
# The C/C++ tests against the library and tool of the `ci` profile (the library's debug checks
# on, nothing compiled again), then under the sanitizers against the release profile that users
# build (LTO; the library alone, whose one dependency compiles quickly).
stage "cmake Release build + ctest" cmake_build_and_test "$build_root/release" -DCMAKE_BUILD_TYPE=Release \
  -DOCTOBATCH_CARGO_PROFILE=ci -DOCTOBATCH_BUILD_TOOLS=ON
stage "Rust tests on the corridor set of ctest" env \
  OCTOBATCH_CORRIDOR_GRAPH="$build_root/release/corridor.graph" cargo test --profile ci --workspace --test graph --test cli -- --ignored
# scalar_tests: the tests of the batches with the AVX2 code switched off, as on ARM boards.
scalar_tests() {
  # (The features of stage 3, so that nothing is compiled again.)
  OCTOBATCH_SCALAR=1 cargo test --profile ci --workspace --test methods
  # The C++ exactness test in its light mode, as in the sanitizer build: every fourth scene, each
  # with every method and thread count (the Rust tests above run the scalar path on all data).
  OCTOBATCH_SCALAR=1 OCTOBATCH_TEST_LIGHT=1 ctest --test-dir "$build_root/release" \
    --output-on-failure -R '^test_compute_update$'
}
stage "scalar path (OCTOBATCH_SCALAR=1)" scalar_tests
# At -O1 with line tables (as AddressSanitizer's documentation suggests): the C++ tests compile
# in half the time of RelWithDebInfo's -O2 -g and run about 15% slower.
# The corridor set is stage 4's (generating it with instrumented OctoMap takes minutes).
sanitize_flags="-O1 -g1 -DNDEBUG"
stage "cmake ASan + UBSan build + ctest" cmake_build_and_test "$build_root/sanitize" \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="$sanitize_flags" \
  -DCMAKE_C_FLAGS_RELWITHDEBINFO="$sanitize_flags" -DOCTOBATCH_SANITIZE=address,undefined -DOCTOBATCH_BUILD_TOOLS=OFF \
  -DOCTOBATCH_CORRIDOR_GRAPH="$build_root/release/corridor.graph"
# The Debian packages of the library and tool that stage 4 built in the `ci` profile, so that
# nothing is compiled again (scripts/deb.sh alone packages the release profile).
stage "Debian packages: build, lintian, install, use" env OCTOBATCH_CARGO_PROFILE=ci bash scripts/deb.sh
stage "Rust tests under TSan, ASan and Miri" bash scripts/sanitizers.sh
stage "fuzz: replay, then each target for ${FUZZ_SECONDS:-60} s" bash scripts/fuzz.sh
