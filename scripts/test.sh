#!/usr/bin/env bash
# Sets up, builds Release with warnings as errors (build-release/), runs every test.
# Exits with ctest's status.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

bash scripts/setup.sh
cmake -S . -B build-release -G Ninja -DCMAKE_BUILD_TYPE=Release -DMOGRAPH_WERROR=ON
cmake --build build-release -j"$(nproc)"

status=0
ctest --test-dir build-release --output-on-failure -j2 || status=$?
exit "$status"
