#!/usr/bin/env bash
# Installs what octobatch's build and tests need on Debian 12 (bookworm), if it is missing:
# cmake, g++, pkg-config, Debian's OctoMap (liboctomap-dev, with its example data) and bzip2;
# with the argument `test` (scripts/test.sh) also what building and checking the Debian packages
# needs (dpkg-dev, file, lintian) and doxygen for the headers' documentation. Idempotent:
# installs nothing when everything is there. Uses sudo only when not root.
# The Rust toolchain comes from rustup (~/.cargo/bin); this puts it on PATH for the caller when
# sourced, and checks that cargo, rustfmt and clippy are there.
set -euo pipefail

packages=(cmake g++ pkg-config liboctomap-dev bzip2 octomap-tools fonts-dejavu-core)
if [[ ${1:-} == test ]]; then
  packages+=(dpkg-dev file lintian doxygen)
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  sudo=()
  if [[ $(id -u) -ne 0 ]]; then
    command -v sudo >/dev/null || { echo "setup: not root and no sudo; install ${missing[*]}" >&2; exit 1; }
    sudo=(sudo)
  fi
  "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update
  "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends "${missing[@]}"
else
  echo "setup: apt packages present (${packages[*]})"
fi

# Rust: rustup's toolchain in ~/.cargo/bin.
case ":$PATH:" in
  *":$HOME/.cargo/bin:"*) ;;
  *) export PATH="$HOME/.cargo/bin:$PATH" ;;
esac
if ! command -v cargo >/dev/null; then
  echo "setup: cargo not found (install Rust with rustup: https://rustup.rs)" >&2
  exit 1
fi
# rustup's proxies exist even without the component, so ask the tools themselves.
if ! cargo fmt --version >/dev/null 2>&1; then
  echo "setup: adding the rustup component rustfmt"
  rustup component add rustfmt
fi
if ! cargo clippy --version >/dev/null 2>&1; then
  echo "setup: adding the rustup component clippy"
  rustup component add clippy
fi
echo "setup: $(cargo --version), $(cmake --version | head -n1), $(g++ --version | head -n1)"
