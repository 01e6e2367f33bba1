#!/usr/bin/env bash
# Installs what mograph needs to build and test (Debian / Ubuntu packages).
# Idempotent: when every package is already installed it only checks (dpkg -s)
# and exits; otherwise it runs apt-get update + apt-get install -y, as root or
# through sudo.
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev libboost-graph-dev libflann-dev liblz4-dev
  nlohmann-json3-dev libcpp-httplib-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libcli11-dev libpng-dev
  python3 python3-yaml
)

if ! command -v dpkg >/dev/null 2>&1; then
  echo "setup: error: dpkg not found; install these packages by hand: ${PACKAGES[*]}" >&2
  exit 1
fi

# Fast path: one dpkg call for all of them.
installed="$(dpkg -s "${PACKAGES[@]}" 2>/dev/null | grep -c '^Status: install ok installed' || true)"
if [ "$installed" -eq "${#PACKAGES[@]}" ]; then
  echo "setup: all ${#PACKAGES[@]} packages are installed"
  exit 0
fi

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg -s "$p" 2>/dev/null | grep -q '^Status: install ok installed'; then
    missing+=("$p")
  fi
done
if [ "${#missing[@]}" -eq 0 ]; then
  echo "setup: all ${#PACKAGES[@]} packages are installed"
  exit 0
fi

SUDO=()
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then
    SUDO=(sudo)
  else
    echo "setup: error: not root and no sudo; missing packages: ${missing[*]}" >&2
    exit 1
  fi
fi

echo "setup: missing: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
"${SUDO[@]}" apt-get update
"${SUDO[@]}" apt-get install -y "${PACKAGES[@]}"
echo "setup: done"
