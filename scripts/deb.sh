#!/usr/bin/env bash
# Builds the Debian packages (cmake/packaging.cmake: liboctobatch0, liboctobatch-dev,
# octobatch-tools), by default in the release profile, checks them with lintian (errors fail;
# warnings are printed), installs them with apt-get, runs the consumer test (cpp_tests/consumer/run.cmake)
# against /usr: find_package(octobatch) and pkg-config, shared, static and fully static; runs the
# tool, and removes the packages again.
# Installing needs root (as CI runs); elsewhere that part, and lintian where it is missing, print
# a SKIPPED line (counted in scripts/test.sh's summary). Under CI=true they fail instead.
# Environment: OCTOBATCH_BUILD_ROOT (default build-ci/), CARGO_TARGET_DIR, JOBS,
# OCTOBATCH_CARGO_PROFILE (the cargo profile packaged, default release; scripts/test.sh packages
# its `ci` build, already compiled).
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo"
build=${OCTOBATCH_BUILD_ROOT:-$repo/build-ci}/deb
target_dir=${CARGO_TARGET_DIR:-$repo/target}
jobs=${JOBS:-$(nproc)}
packages=(liboctobatch0 liboctobatch-dev octobatch-tools)

# skip <what> <reason>: reports a part that cannot run here; under CI=true it fails.
skip() {
  echo "SKIPPED: $1 ($2)"
  [[ -n ${OCTOBATCH_SKIP_LOG:-} ]] && echo "SKIPPED: $1 ($2)" >>"$OCTOBATCH_SKIP_LOG"
  if [[ ${CI:-} == true ]]; then
    echo "deb.sh: CI=true, so a skipped part fails" >&2
    exit 1
  fi
}

echo "=== the Debian packages"
rm -rf "$build"
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release -DCMAKE_INSTALL_PREFIX=/usr \
  -DOCTOBATCH_BUILD_TESTS=OFF -DOCTOBATCH_BUILD_EXAMPLES=OFF -DOCTOBATCH_BUILD_TOOLS=ON \
  -DOCTOBATCH_CARGO_TARGET_DIR="$target_dir" -DOCTOBATCH_CARGO_PROFILE="${OCTOBATCH_CARGO_PROFILE:-release}" >/dev/null
cmake --build "$build" -j "$jobs"
(cd "$build" && cpack -G DEB)
debs=("$build"/*.deb)
for deb in "${debs[@]}"; do
  echo "--- $(basename "$deb")"
  dpkg-deb --field "$deb" Package Version Depends
done

if command -v lintian >/dev/null; then
  echo "=== lintian (errors fail; the warnings are listed)"
  # Exit code 1 only for errors (lintian's default --fail-on error).
  lintian --tag-display-limit 0 "${debs[@]}"
else
  skip "lintian on the packages" "no lintian: apt-get install lintian"
fi

if [[ $(id -u) != 0 ]]; then
  skip "installing the packages" "not root"
  exit 0
fi
remove() { apt-get remove -y --purge "${packages[@]}" >/dev/null 2>&1 || true; }
trap remove EXIT
echo "=== apt-get install ./*.deb"
apt-get install -y "${debs[@]}"

echo "=== the consumer against /usr: find_package(octobatch), pkg-config (cpp_tests/consumer/run.cmake)"
abi=$(sed -n 's/^abi = "\(.*\)"$/\1/p' Cargo.toml)
version=$(dpkg-deb --field "$build/liboctobatch${abi}"_*.deb Version)
cmake -DPREFIX=/usr -DLIBDIR="lib/$(dpkg-architecture -qDEB_HOST_MULTIARCH)" -DWORK_DIR="$build/consumer" \
  -DVERSION="${version%-*}" -DABI="$abi" \
  -P cpp_tests/consumer/run.cmake
echo "=== the tool"
octobatch --version

remove
trap - EXIT
for p in "${packages[@]}"; do
  if dpkg -s "$p" >/dev/null 2>&1; then
    echo "deb.sh: $p is still installed" >&2
    exit 1
  fi
done
echo "=== Debian packages: built, checked, installed, used and removed"
