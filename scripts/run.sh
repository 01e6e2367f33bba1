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

# ---- What "run" does: start the HTTP service. ----
# No arguments: serves the graph `default` built from the built-in generated
# locomotion set (units: cm). `--bvh DIR` builds `default` from real clips
# instead; every other `mograph serve` flag passes through (see --help).
run() {
  local port=8080 prev=""
  for a in "$@"; do
    if [ "$prev" = "--port" ]; then port="$a"; fi
    prev="$a"
  done
  echo "mograph: starting the service on http://127.0.0.1:${port} (Ctrl-C stops it)"
  echo "  web page: http://127.0.0.1:${port}/ (served by the service)"
  # The server prints its own "serve: try: curl ..." line once it answers: with the token
  # header when one is set, and none when there is no graph to try (--no-default).
  echo "  try:      the 'serve: try:' line below, once the service is up"
  exec "$MOGRAPH" serve "$@"
}
run "$@"
