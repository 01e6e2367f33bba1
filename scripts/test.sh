#!/usr/bin/env bash
# Everything CI runs (.ci/run calls this and nothing else), in timed parts:
#   1. setup: build packages + test tools (scripts/setup.sh --test: curl, Blender, Node.js);
#      three.js from tests/interop/package-lock.json (npm ci, into the cache dir the interop
#      tests read). Without network the tools that could not be installed are reported and
#      their tests skip, saying why; everything else still runs.
#   2. Release build, warnings as errors (build-release/), and every ctest test:
#      unit, real data, CLI, docs examples, interop, hostile, deploy.
#   3. The unit test programs of core, graph, api and server again under ASan + UBSan
#      (build-asan/, -O1, no debug info), without the real-data and the end-to-end tests
#      (see SANITIZE_TARGETS below). MOGRAPH_SANITIZE_PASS=0 skips it.
#   4. The web page's browser test (clients/web/e2e/synthesize.mjs, headless Chromium through
#      playwright-core from clients/web/e2e/package-lock.json): required, it fails when
#      Chromium, Node.js or playwright-core is missing (MOGRAPH_REQUIRE_E2E=0 skips it, loudly).
# Real data is required: MOGRAPH_REQUIRE_DATA=1 (default here) makes a test whose clips
# are missing ($MOGRAPH_DATA, default ../shared/data/bvh) fail instead of skip; run
# `MOGRAPH_REQUIRE_DATA=0 bash scripts/test.sh` where the data is not available.
# Exits non-zero if any part failed; prints each part's wall time at the end (README.md
# gives the measured figures).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

export MOGRAPH_REQUIRE_DATA="${MOGRAPH_REQUIRE_DATA:-1}"
ncpu="$(nproc)"
times=()
status=0

part() {  # part NAME COMMAND...: runs, times, records a failure without stopping
  local name="$1" start rc=0
  shift
  start="$(date +%s)"
  echo "== test.sh: $name"
  "$@" || rc=$?
  local took=$(($(date +%s) - start))
  times+=("$(printf '%-34s %5d s%s' "$name" "$took" "$([ "$rc" -eq 0 ] || echo "  (FAILED, status $rc)")")")
  [ "$rc" -eq 0 ] || status=1
  return 0
}

# three.js, pinned by tests/interop/package-lock.json, into $MOGRAPH_THREE_DIR (default
# ~/.cache/mograph-interop, where tests/interop/interop_test.cc looks). Reinstalled only
# when the lock changed. Registry unreachable: a warning; the three.js tests then skip
# (they are not listed in MOGRAPH_REQUIRE_INTEROP).
three_dir="${MOGRAPH_THREE_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/mograph-interop}"
export MOGRAPH_THREE_DIR="$three_dir"
install_three() {
  if ! command -v npm > /dev/null; then
    echo "test.sh: warning: npm missing: the three.js interop tests will skip" >&2
    return 0
  fi
  local loader="$three_dir/node_modules/three/examples/jsm/loaders/BVHLoader.js"
  if [ -f "$loader" ] && cmp -s tests/interop/package-lock.json "$three_dir/package-lock.json"; then
    echo "test.sh: three.js $(node -p "require('$three_dir/node_modules/three/package.json').version") installed"
    return 0
  fi
  mkdir -p "$three_dir"
  cp tests/interop/package.json tests/interop/package-lock.json "$three_dir/"
  if ! timeout 600 npm ci --prefix "$three_dir" --no-audit --no-fund --loglevel=error; then
    echo "test.sh: warning: npm ci failed (registry unreachable?): the three.js interop tests will skip" >&2
  fi
  return 0
}

# The interop tools that are there: their tests must run (fail, not skip, if they cannot).
require_interop() {
  local req=()
  command -v blender > /dev/null && req+=(blender)
  command -v node > /dev/null && [ -f "$three_dir/node_modules/three/examples/jsm/loaders/BVHLoader.js" ] && req+=(three)
  MOGRAPH_REQUIRE_INTEROP="$(IFS=,; echo "${req[*]:-}")"
  export MOGRAPH_REQUIRE_INTEROP
  echo "test.sh: interop tools required to run: ${MOGRAPH_REQUIRE_INTEROP:-none}"
}

# playwright-core, pinned by clients/web/e2e/package-lock.json, into $MOGRAPH_E2E_DIR (default
# ~/.cache/mograph-e2e, where the browser test is run from), the same way as three.js. The
# browser is Debian's chromium (setup.sh --test), never `npx playwright install`.
export MOGRAPH_REQUIRE_E2E="${MOGRAPH_REQUIRE_E2E:-1}"
e2e_dir="${MOGRAPH_E2E_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/mograph-e2e}"
e2e_missing() {  # prints what the browser test lacks, nothing when it can run
  command -v node > /dev/null || echo -n "node "
  [ -x "${CHROMIUM:-/usr/bin/chromium}" ] || echo -n "${CHROMIUM:-/usr/bin/chromium} "
  [ -f "$e2e_dir/node_modules/playwright-core/package.json" ] || echo -n "playwright-core (in $e2e_dir) "
}
install_playwright() {
  if [ -f "$e2e_dir/node_modules/playwright-core/package.json" ] &&
     cmp -s clients/web/e2e/package-lock.json "$e2e_dir/package-lock.json"; then
    echo "test.sh: playwright-core $(node -p "require('$e2e_dir/node_modules/playwright-core/package.json').version") installed"
    return 0
  fi
  mkdir -p "$e2e_dir"
  cp clients/web/e2e/package.json clients/web/e2e/package-lock.json "$e2e_dir/"
  if ! command -v npm > /dev/null || ! timeout 600 npm ci --prefix "$e2e_dir" --no-audit --no-fund --loglevel=error; then
    echo "test.sh: error: playwright-core not installed (npm missing or npm ci failed): the browser test cannot run" >&2
    [ "$MOGRAPH_REQUIRE_E2E" = 1 ] && return 1
  fi
  return 0
}
browser_e2e() {
  local missing repo
  missing="$(e2e_missing)"
  if [ -n "$missing" ]; then
    if [ "$MOGRAPH_REQUIRE_E2E" = 1 ]; then
      echo "test.sh: error: the browser test cannot run, missing: $missing(scripts/setup.sh --test installs chromium and Node.js; MOGRAPH_REQUIRE_E2E=0 skips the test)" >&2
      return 1
    fi
    echo "test.sh: WARNING: browser test SKIPPED (MOGRAPH_REQUIRE_E2E=0), missing: $missing" >&2
    return 0
  fi
  repo="$(pwd)"
  # playwright-core resolves from the current directory: run from where it is installed.
  (cd "$e2e_dir" && CHROMIUM="${CHROMIUM:-/usr/bin/chromium}" timeout 600 node "$repo/clients/web/e2e/synthesize.mjs" \
    --mograph "$repo/build-release/tools/mograph" --screenshot "$repo/build-release/mograph-e2e.png")
}

release() {
  cmake -S . -B build-release -G Ninja -DCMAKE_BUILD_TYPE=Release -DMOGRAPH_WERROR=ON > /dev/null &&
    cmake --build build-release -j"$ncpu"
}

# Under the sanitizers: the unit test programs of core, graph and api (tests/core, graph,
# api), on the generated and synthetic fixtures they build themselves. The server's
# in-process HTTP tests (tests/server) ran here until 2026-12-17; CI's run reached 1758 s
# of the 1800 s budget with them (their ASan build is ~200 s), so they run in the Release
# pass only. Left out, to keep the whole CI run under 30
# minutes on 2 cores: the real-data tests (MOGRAPH_DATA points at an empty directory, so
# they skip: they run the same code paths as the fixtures, over minutes of data) and the
# CLI, docs, interop, hostile, quality and deploy tests (other processes, long timeouts;
# they run in the Release pass). The fuzz targets' seed runs (label fuzz: the BVH,
# graph-file and both request parsers on their corpora) run here too: they are small, and
# the sanitizers are what make them worth running. Precompiled headers (CMakeLists.txt
# MOGRAPH_PCH) pay for most of the server's programs' compile time.
SANITIZE_TARGETS=(mograph_core_tests mograph_graph_tests mograph_api_tests bvh_reader_corpus
  synthesize_request_corpus graph_request_corpus graph_file_corpus graph_file_seeds_corpus)
sanitized_build() {
  # -O1 (the usual level for ASan: clear reports, and about the compile time of -O3 with
  # the sanitizers), no debug info (-g costs compile and link time; reports name the
  # functions from the symbol table), precompiled headers (MOGRAPH_PCH). The checks:
  # CMakeLists.txt MOGRAPH_SANITIZE.
  cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS_RELEASE="-O1 -DNDEBUG" \
    -DMOGRAPH_SANITIZE=ON -DMOGRAPH_PCH=ON > /dev/null &&
    cmake --build build-asan -j"$ncpu" --target "${SANITIZE_TARGETS[@]}"
}
sanitized_tests() {
  local empty rc=0
  empty="$(mktemp -d)"
  # Only the unit programs are built there: -E drops the placeholders ctest lists for the
  # programs not built (NAME_NOT_BUILT), -LE the tests of other labels.
  (cd build-asan && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 \
    UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 MOGRAPH_DATA="$empty" MOGRAPH_REQUIRE_DATA=0 \
    ctest --output-on-failure -j"$ncpu" -LE 'interop|hostile|cli|docs|deploy|quality' -E '_NOT_BUILT') || rc=$?
  rmdir "$empty"
  return "$rc"
}

part "setup (packages, test tools)" bash scripts/setup.sh --test
part "three.js (npm ci)" install_three
part "playwright-core (npm ci)" install_playwright
require_interop
part "release build" release
part "release tests (ctest -j2)" ctest --test-dir build-release --output-on-failure -j2
part "browser e2e (clients/web/e2e)" browser_e2e
if [ "${MOGRAPH_SANITIZE_PASS:-1}" = "1" ]; then
  part "asan+ubsan build (unit tests)" sanitized_build
  part "asan+ubsan unit tests" sanitized_tests
fi

echo "== test.sh: wall time per part"
printf '  %s\n' "${times[@]}"
exit "$status"
