#!/usr/bin/env bash
# Fuzzing of octobatch (the cargo-fuzz crate in fuzz/, see its src/lib.rs):
#   1. makes the seed corpora from Debian's OctoMap data (scripts/fuzz-corpus.sh);
#   2. replays every corpus and regression file on stable, through the same functions the fuzz
#      targets run:
#        cargo test --manifest-path fuzz/Cargo.toml --release --no-default-features
#      (with CI=true a target without corpus files fails);
#   3. where `cargo +nightly` exists, runs every fuzz target for FUZZ_SECONDS (default 60),
#      FUZZ_JOBS at a time (default: the number of cores), installing cargo-fuzz first when it is
#      missing (cargo install cargo-fuzz --locked, about 3.5 minutes on a 2-core machine); else
#      prints "SKIPPED: fuzzing (<reason>)".
# A crash stops the script with the target's log and the input, saved as
# fuzz/artifacts/<target>/crash-*; `cargo +nightly fuzz run <target> <that file>` reproduces it.
# Environment: FUZZ_SECONDS, FUZZ_JOBS, FUZZ_TARGETS (names, space-separated; default all),
# FUZZ_INSTALL=0 (never install cargo-fuzz), CI.
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo"
export PATH="$HOME/.cargo/bin:$PATH"

seconds=${FUZZ_SECONDS:-60}
jobs=${FUZZ_JOBS:-$(nproc)}
targets=${FUZZ_TARGETS:-"bt ot graph pcd text compute_update map_ops c_abi"}
start=$SECONDS
# The c_abi target writes its files into a directory under TMPDIR: here one of this run's own,
# removed at the end.
fuzz_tmp=$(mktemp -d)
trap 'rm -rf "$fuzz_tmp"' EXIT
export TMPDIR=$fuzz_tmp

echo "=== fuzz: seed corpora"
bash scripts/fuzz-corpus.sh

echo "=== fuzz: replay of the corpora (stable)"
cargo test --manifest-path fuzz/Cargo.toml --release --no-default-features
echo "replay: $((SECONDS - start)) s so far"

# skipped <reason>: reports that the fuzzing cannot run here (counted in scripts/test.sh's
# summary) and ends the script.
skipped() {
  echo "SKIPPED: fuzzing ($1)"
  [[ -n ${OCTOBATCH_SKIP_LOG:-} ]] && echo "SKIPPED: fuzzing ($1)" >>"$OCTOBATCH_SKIP_LOG"
  exit 0
}
if ! cargo +nightly --version >/dev/null 2>&1; then
  skipped "no nightly toolchain: rustup toolchain install nightly"
fi
if ! cargo fuzz --version >/dev/null 2>&1; then
  if [[ ${FUZZ_INSTALL:-1} == 0 ]]; then
    skipped "no cargo-fuzz, and FUZZ_INSTALL=0"
  fi
  echo "=== fuzz: cargo install cargo-fuzz --locked"
  install_start=$SECONDS
  cargo install cargo-fuzz --locked
  echo "cargo-fuzz installed in $((SECONDS - install_start)) s"
fi

echo "=== fuzz: build (nightly, AddressSanitizer)"
cargo +nightly fuzz build -O

logs=$repo/fuzz/target/fuzz-logs
mkdir -p "$logs"
# run_target <name>: fuzzes one target for $seconds; its log goes to $logs/<name>.log.
# The structured targets get inputs of bounded size (their decoders read no more); the
# readers take the default, the largest seed.
run_target() {
  local t=$1 len=()
  case $t in
    map_ops) len=(-max_len=256) ;;
    c_abi) len=(-max_len=512) ;;
    compute_update) len=(-max_len=1024) ;;
  esac
  mkdir -p "fuzz/corpus/$t"
  cargo +nightly fuzz run -O "$t" -- -max_total_time="$seconds" -timeout=30 "${len[@]}" \
    -print_final_stats=1 >"$logs/$t.log" 2>&1
}

echo "=== fuzz: every target for $seconds s, $jobs at a time"
failed=()
pids=()
names=()
# wait_all: waits for the running targets and reports each.
wait_all() {
  local i
  for i in "${!pids[@]}"; do
    local t=${names[$i]}
    if wait "${pids[$i]}"; then
      local runs
      runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$logs/$t.log" | tail -1)
      printf '%-16s %10s executions, no crash\n' "$t" "${runs:-?}"
    else
      failed+=("$t")
      echo "--- $t FAILED; the end of its log ($logs/$t.log):"
      tail -n 60 "$logs/$t.log"
    fi
  done
  pids=()
  names=()
}
for t in $targets; do
  run_target "$t" &
  pids+=($!)
  names+=("$t")
  if ((${#pids[@]} >= jobs)); then
    wait_all
  fi
done
wait_all

echo "fuzz: $((SECONDS - start)) s in all"
if ((${#failed[@]})); then
  echo "=== fuzzing found crashes in: ${failed[*]} (inputs in fuzz/artifacts/)"
  exit 1
fi
