#!/usr/bin/env bash
# Interop check (docs/interop.md): installs Blender (Debian package) and three.js (npm
# package `three`, into a cache directory outside the repository), builds the `mograph`
# CLI and the interop tests, and runs them: our BVH files as Blender's importer and
# three.js's BVHLoader read them, against our own forward kinematics.
# Idempotent: installs only what is missing. Not part of scripts/test.sh (Blender is
# ~190 Debian packages); there the interop tests skip themselves when the tools are absent.
#
# Environment:
#   MOGRAPH_BUILD_DIR   build directory (default build-release, the one scripts/test.sh uses)
#   MOGRAPH_THREE_DIR   where `three` is installed (default $XDG_CACHE_HOME/mograph-interop,
#                       i.e. ~/.cache/mograph-interop); the tests look there too
#   MOGRAPH_THREE_VERSION  npm version of three (default 0.160.0)
#   MOGRAPH_INTEROP_OUT keep the written BVH files and the tools' JSON in this directory
# Exits with ctest's status.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

build_dir="${MOGRAPH_BUILD_DIR:-build-release}"
three_dir="${MOGRAPH_THREE_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/mograph-interop}"
three_version="${MOGRAPH_THREE_VERSION:-0.160.0}"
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

installed=""
pkg="$three_dir/node_modules/three/package.json"
if [ -f "$pkg" ]; then
  installed="$(node -e 'console.log(require(process.argv[1]).version)' "$pkg")"
fi
if [ "$installed" != "$three_version" ]; then
  echo "interop: npm install three@$three_version into $three_dir"
  mkdir -p "$three_dir"
  [ -f "$three_dir/package.json" ] || echo '{"private": true}' > "$three_dir/package.json"
  npm install --prefix "$three_dir" --no-audit --no-fund --silent "three@$three_version"
fi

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
