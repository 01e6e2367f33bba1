#!/usr/bin/env bash
# Sets up, builds the `mograph` executable (Release, build-release/) and runs it.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

bash scripts/setup.sh
# No -DMOGRAPH_WERROR here: an existing build-release keeps the value test.sh set,
# so switching between the two scripts never forces a full rebuild.
cmake -S . -B build-release -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build build-release -j"$(nproc)" --target mograph
MOGRAPH="$PWD/build-release/tools/mograph"

# ---- What "run" does: the single place to change (the HTTP service replaces this). ----
# For now: write the built-in locomotion set to a scratch directory and describe one clip.
run() {
  local out
  out="$(mktemp -d)"
  trap 'rm -rf "$out"' EXIT
  "$MOGRAPH" generate --out "$out"
  "$MOGRAPH" info "$out/walk_straight.bvh"
}
run "$@"
