#!/usr/bin/env bash
# Runs octobatch's Rust tests under the sanitizers and Miri, each as a named step with its time
# (the C/C++ tests run under AddressSanitizer and UndefinedBehaviorSanitizer in scripts/test.sh):
#   1. TSan: the Rust tests that run threads (the team of src/batch/team.rs, the parallel apply
#      of src/map/parallel.rs, the methods on several threads, the C ABI on three threads) built
#      with nightly's -Zsanitizer=thread and -Zbuild-std. Chosen over a TSan build of the C++
#      tests, which would see only the C++ side: there the Rust library, where the threads and
#      their synchronisation live, is not instrumented. -Zbuild-std (the rust-src component)
#      instruments std as well; without it TSan reports false races inside std's own
#      synchronisation, so the step is skipped without rust-src.
#   2. Rust ASan: the library's unit tests and the integration tests built with nightly's
#      -Zsanitizer=address (optimised, without LTO), as the C++ ASan build of scripts/test.sh
#      does for the C++ side.
#   3. Miri: the unit tests of the modules with `unsafe` (team, grid, merge, store, the parallel
#      apply's map tests, the C ABI's poisoning) and the C ABI test (tests/ffi.rs), on small inputs (`cfg!(miri)`),
#      compiled with AVX2 and POPCNT enabled, under Stacked Borrows (Miri's default, the
#      stricter model) with its leak check. packet.rs and grid.rs take their AVX2 paths only with
#      BMI2 too, which this build leaves off: interpreted, they are too slow for CI.
# Each step first checks that its tools are there (nightly, the miri and rust-src components,
# the sanitizer runtimes, by a tiny compile and run) and otherwise prints a visible
#   SKIPPED: <step> (<reason>)
# line and goes on with the next. A step that runs and fails fails the script, after the other
# steps have run; the summary lists every step as passed, FAILED or SKIPPED.
# Environment: JOBS (default: the number of cores), CARGO_TARGET_DIR (the sanitizer and Miri
# builds use subdirectories of it), OCTOBATCH_NIGHTLY (the nightly toolchain's name, default
# nightly).
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo"
source scripts/setup.sh

jobs=${JOBS:-$(nproc)}
target_dir=${CARGO_TARGET_DIR:-$repo/target}
nightly=${OCTOBATCH_NIGHTLY:-nightly}
host=x86_64-unknown-linux-gnu
scratch=$(mktemp -d)

timings=()
failed=()
total_start=$SECONDS
summary() {
  local rc=$?
  rm -rf "$scratch"
  echo
  if ((${#failed[@]})); then
    echo "=== FAILED: ${failed[*]}"
    rc=1
  elif ((rc != 0)); then
    echo "=== FAILED (exit code $rc)"
  else
    echo "=== sanitizer and Miri steps done (see SKIPPED lines, if any)"
  fi
  ((${#timings[@]})) && printf '%s\n' "${timings[@]}"
  printf '%-44s %5ds\n' "total" $((SECONDS - total_start))
  exit "$rc"
}
trap summary EXIT

# skip <name> <reason>: reports a step that cannot run here.
skip() {
  echo
  echo "SKIPPED: $1 ($2)"
  # Counted in the summary of scripts/test.sh.
  [[ -n ${OCTOBATCH_SKIP_LOG:-} ]] && echo "SKIPPED: $1 ($2)" >>"$OCTOBATCH_SKIP_LOG"
  timings+=("$(printf '%-44s %6s' "$1" SKIPPED)")
}

# step <name> <command>...: runs one step under `set -e` in a subshell, records its time and
# whether it passed; a failure is remembered and the script goes on with the next step.
step() {
  local name=$1 start=$SECONDS rc=0
  shift
  echo
  echo "=== $name"
  set +e
  (
    set -euo pipefail
    "$@"
  )
  rc=$?
  set -e
  if ((rc == 0)); then
    timings+=("$(printf '%-44s %5ds' "$name" $((SECONDS - start)))")
  else
    timings+=("$(printf '%-44s %5ds  FAILED (exit code %d)' "$name" $((SECONDS - start)) "$rc")")
    failed+=("$name")
  fi
}

# --- what is there ------------------------------------------------------------------------------

have_nightly() { rustc "+$nightly" --version >/dev/null 2>&1; }
# rust-src: the standard library's sources, for -Zbuild-std and Miri's sysroot.
have_rust_src() {
  local sysroot
  sysroot=$(rustc "+$nightly" --print sysroot 2>/dev/null) &&
    [[ -f $sysroot/lib/rustlib/src/rust/library/Cargo.lock ]]
}
have_miri() { cargo "+$nightly" miri --version >/dev/null 2>&1; }
# A nightly toolchain without them (a fresh rustup install of nightly has neither): added where
# rustup can (best effort; without a network the steps below are skipped, visibly).
if have_nightly && ! { have_rust_src && have_miri; } && command -v rustup >/dev/null; then
  echo "sanitizers: adding the nightly components rust-src and miri"
  timeout 600 rustup "+$nightly" component add rust-src miri || echo "sanitizers: could not add them"
fi
# rust_sanitizer <name>: whether nightly rustc builds and runs a program with -Zsanitizer=<name>
# (its runtime is there). The probe links the uninstrumented std, which newer nightlies refuse
# for some sanitizers unless told that the mismatch is meant; older ones do not know that flag.
rust_sanitizer() {
  echo 'fn main() {}' >"$scratch/probe.rs"
  local flags
  for flags in "-Cunsafe-allow-abi-mismatch=sanitizer" ""; do
    # shellcheck disable=SC2086 # $flags: one flag or none
    if rustc "+$nightly" -Zsanitizer="$1" $flags --target "$host" "$scratch/probe.rs" \
      -o "$scratch/probe-rust-$1" >/dev/null 2>&1; then
      "$scratch/probe-rust-$1" >/dev/null 2>&1
      return
    fi
  done
  return 1
}

# --- the steps ----------------------------------------------------------------------------------

# The library's package alone: the command-line tool's crate (tools/) and its dependencies are
# not compiled again for every instrumented build.
library=(-p octobatch)

# The release profile without LTO and with many codegen units, so that the sanitized builds
# compile in a fraction of the time; line tables for readable reports.
fast_release=(
  env CARGO_PROFILE_RELEASE_LTO=false CARGO_PROFILE_RELEASE_CODEGEN_UNITS=16
  CARGO_PROFILE_RELEASE_DEBUG=line-tables-only
)

tsan_rust() {
  # The map's blocks in a Vec: TSan does not follow mremap (see src/map/pages.rs).
  local cargo=("${fast_release[@]}" RUSTFLAGS="-Zsanitizer=thread --cfg octobatch_vec_arena"
    RUSTDOCFLAGS="-Zsanitizer=thread --cfg octobatch_vec_arena"
    TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1"
    cargo "+$nightly" test -Zbuild-std --target "$host" --release -j "$jobs" "${library[@]}"
    --target-dir "$target_dir/sanitize-thread")
  "${cargo[@]}" --lib -- batch::team batch::method::auto map::tests
  "${cargo[@]}" --test ffi
  # The methods on 1 to 16 threads: the team's every step (prepare, cast, merge) with real work.
  "${cargo[@]}" --test methods -- repeated_calls degenerate_scans cross_thread_duplicates
}

asan_rust() {
  local cargo=("${fast_release[@]}" RUSTFLAGS="-Zsanitizer=address" RUSTDOCFLAGS="-Zsanitizer=address"
    ASAN_OPTIONS="detect_leaks=1"
    cargo "+$nightly" test --target "$host" --release -j "$jobs" "${library[@]}"
    --target-dir "$target_dir/sanitize-address")
  "${cargo[@]}" --lib --tests
}

miri() {
  # AVX2 and POPCNT on, for Miri's x86 intrinsics (without BMI2 the packets and the grid's AVX2
  # paths are not chosen: see the top of this file).
  cargo "+$nightly" miri setup
  local cargo=(env RUSTFLAGS="-Ctarget-feature=+avx2,+popcnt"
    cargo "+$nightly" miri test "${library[@]}" --target-dir "$target_dir/miri")
  "${cargo[@]}" --lib -- batch::team batch::method::auto batch::grid batch::merge map::store map::tests ffi::tests
  "${cargo[@]}" --test ffi -- batches_through bad_arguments a_map
}

# --- run them -----------------------------------------------------------------------------------

if ! have_nightly; then
  skip "TSan: Rust tests of the team, apply, methods" "no $nightly toolchain (rustup toolchain install $nightly)"
elif ! have_rust_src; then
  skip "TSan: Rust tests of the team, apply, methods" "no rust-src for -Zbuild-std (rustup +$nightly component add rust-src)"
elif ! rust_sanitizer thread; then
  skip "TSan: Rust tests of the team, apply, methods" "rustc +$nightly -Zsanitizer=thread cannot build and run a program"
else
  step "TSan: Rust tests of the team, apply, methods" tsan_rust
fi

if ! have_nightly; then
  skip "ASan: Rust unit and integration tests" "no $nightly toolchain (rustup toolchain install $nightly)"
elif ! rust_sanitizer address; then
  skip "ASan: Rust unit and integration tests" "rustc +$nightly -Zsanitizer=address cannot build and run a program"
else
  step "ASan: Rust unit and integration tests" asan_rust
fi

if ! have_nightly; then
  skip "Miri: unsafe modules and the C ABI" "no $nightly toolchain (rustup toolchain install $nightly)"
elif ! have_miri; then
  skip "Miri: unsafe modules and the C ABI" "no miri component (rustup +$nightly component add miri rust-src)"
elif ! have_rust_src; then
  skip "Miri: unsafe modules and the C ABI" "no rust-src for Miri's sysroot (rustup +$nightly component add rust-src)"
else
  step "Miri: unsafe modules and the C ABI" miri
fi
