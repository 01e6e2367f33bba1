#!/usr/bin/env bash
# Interop check (docs/interop.md): installs Blender (Debian package) and three.js (npm
# package `three`, into a cache directory outside the repository), builds the `mograph`
# CLI and the interop tests, and runs them: our BVH files as Blender's importer and
# three.js's BVHLoader read them, against our own forward kinematics.
# Idempotent: installs only what is missing. scripts/test.sh installs the same tools
# (three.js pinned by tests/interop/package-lock.json) and runs these tests with the rest;
# this script runs the interop tests alone.
#
# Environment:
#   MOGRAPH_BUILD_DIR   build directory (default build-release, the one scripts/test.sh uses)
#   MOGRAPH_THREE_DIR   where `three` is installed (default $XDG_CACHE_HOME/mograph-interop,
#                       i.e. ~/.cache/mograph-interop); the tests look there too
#   MOGRAPH_INTEROP_OUT keep the written BVH files and the tools' JSON in this directory
# Exits with ctest's status.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

build_dir="${MOGRAPH_BUILD_DIR:-build-release}"
three_dir="${MOGRAPH_THREE_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/mograph-interop}"
export MOGRAPH_THREE_DIR="$three_dir"

sudo_cmd=()
if [ "$(id -u)" != 0 ]; then sudo_cmd=(sudo); fi

missing=()
command -v blender > /dev/null || missing+=(blender)
command -v node > /dev/null || missing+=(nodejs)
command -v npm > /dev/null || missing+=(npm)
if [ "${#missing[@]}" -gt 0 ]; then
  echo "interop: installing ${missing[*]} (apt-get)"
  "${sudo_cmd[@]}" apt-get update
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y "${missing[@]}"
fi

lock=tests/interop/package-lock.json
if ! [ -f "$three_dir/node_modules/three/examples/jsm/loaders/BVHLoader.js" ] || ! cmp -s "$lock" "$three_dir/package-lock.json"; then
  echo "interop: npm ci (three.js pinned by $lock) into $three_dir"
  mkdir -p "$three_dir"
  cp tests/interop/package.json "$lock" "$three_dir/"
  npm ci --prefix "$three_dir" --no-audit --no-fund --loglevel=error
fi
three_version="$(node -p "require('$three_dir/node_modules/three/package.json').version")"
echo "interop: $(blender --version 2> /dev/null | head -1), node $(node --version), three $three_version"

bash scripts/setup.sh
cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=Release -DMOGRAPH_WERROR=ON > /dev/null
cmake --build "$build_dir" -j"$(nproc)" --target mograph mograph_interop_tests

log="$build_dir/interop.log"
status=0
ctest --test-dir "$build_dir" -L interop -j2 -V > "$log" 2>&1 || status=$?
grep -E '\[interop\]' "$log" | sed -E 's/^[0-9]+: //' || true
grep -E 'Skipped|SKIPPED \]|tests passed|tests failed|\*\*\*Failed' "$log" | sed -E 's/^[0-9]+: //' || true
echo "interop: full log in $log"
exit "$status"
