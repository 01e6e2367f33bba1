#!/usr/bin/env bash
# Installs what mograph needs to build and test (Debian / Ubuntu packages).
# Idempotent: when every package is already installed it only checks (dpkg -s)
# and exits; otherwise it runs apt-get update + apt-get install -y, as root or
# through sudo.
#
# --test (scripts/test.sh): also the tools the tests drive from outside: curl (the docs
# examples, tests/docs), Blender and Node.js + npm (the interop tests, tests/interop;
# Blender is ~190 packages, a few minutes on a fresh machine), Chromium (the web page's
# browser test, clients/web/e2e: Debian's /usr/bin/chromium driven by playwright-core).
# If those cannot be installed (no network), setup says so and continues: the tests that
# need them skip and say why (the browser test fails instead: scripts/test.sh requires
# it unless MOGRAPH_REQUIRE_E2E=0); the build packages above are still required.
set -euo pipefail

TEST_PACKAGES=()
if [ "${1:-}" = "--test" ]; then
  TEST_PACKAGES=(curl blender nodejs npm chromium)
fi

PACKAGES=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev libboost-graph-dev libflann-dev liblz4-dev
  nlohmann-json3-dev libcpp-httplib-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libcli11-dev libpng-dev libtbb-dev libfmt-dev
  python3 python3-yaml
)

if ! command -v dpkg >/dev/null 2>&1; then
  echo "setup: error: dpkg not found; install these packages by hand: ${PACKAGES[*]}" >&2
  exit 1
fi

# The test tools: installed when missing, never fatal (tests say what is missing).
if [ "${#TEST_PACKAGES[@]}" -gt 0 ]; then
  test_missing=()
  # By command, not by package: node and npm may come from elsewhere (NodeSource's nodejs
  # carries npm, and conflicts with Debian's npm package).
  for p in "${TEST_PACKAGES[@]}"; do
    cmd="$p"
    [ "$p" = nodejs ] && cmd=node
    command -v "$cmd" >/dev/null 2>&1 || test_missing+=("$p")
  done
  if [ "${#test_missing[@]}" -gt 0 ]; then
    sudo_test=()
    [ "$(id -u)" -ne 0 ] && command -v sudo >/dev/null 2>&1 && sudo_test=(sudo)
    echo "setup: test tools missing: ${test_missing[*]}"
    if ! { DEBIAN_FRONTEND=noninteractive "${sudo_test[@]}" apt-get update &&
           DEBIAN_FRONTEND=noninteractive "${sudo_test[@]}" apt-get install -y "${test_missing[@]}"; }; then
      echo "setup: warning: could not install ${test_missing[*]}: the tests that need them will skip, saying why" >&2
    fi
  else
    echo "setup: test tools installed: ${TEST_PACKAGES[*]}"
  fi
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
