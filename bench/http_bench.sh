#!/usr/bin/env bash
# Synthesize throughput of `mograph serve` on loopback, measured with wrk.
#
# Starts `mograph serve --bvh $MOGRAPH_DATA/cmu` on a free loopback port with a
# scratch data dir, waits until the `default` graph is ready, checks one request
# with curl, then runs wrk (bounded: -t2 -c8 -d10s by default) POSTing a 10 s walk:
# ~14 m at 1.4 m/s = 248 CMU units (1 unit ~ 0.0564 m), as an L (160 units along
# +Z, then 88 along +X). Prints requests/s and the latency percentiles; stops the
# server (SIGTERM) at the end.
#
# Environment: MOGRAPH (binary, default build/tools/mograph), MOGRAPH_DATA (default
# /work/shared/data/bvh), BVH_DIR (default $MOGRAPH_DATA/cmu; "generated" = the
# built-in generated set in centimetres, with a 12 m L path = 10 s at its 1.2 m/s),
# BENCH_PATH (the JSON path, overrides the default), PORT (default 18080),
# WRK_THREADS / WRK_CONNS / WRK_DURATION (2 / 8 / 10s), DEADLINE_MS (2000),
# SERVE_SYNTHESES (syntheses running at once, --max-syntheses; default 0: the server's own choice).
set -euo pipefail

ROOT="$(cd "$(dirname "$0")/.." && pwd)"
MOGRAPH="${MOGRAPH:-$ROOT/build/tools/mograph}"
DATA="${MOGRAPH_DATA:-/work/shared/data/bvh}"
BVH_DIR="${BVH_DIR:-$DATA/cmu}"
PORT="${PORT:-18080}"
WRK_THREADS="${WRK_THREADS:-2}"
WRK_CONNS="${WRK_CONNS:-8}"
WRK_DURATION="${WRK_DURATION:-10s}"
DEADLINE_MS="${DEADLINE_MS:-2000}"
SERVE_SYNTHESES="${SERVE_SYNTHESES:-0}"
if [ "$BVH_DIR" = "generated" ]; then
  BENCH_PATH="${BENCH_PATH:-[[0,0],[0,800],[400,800]]}"
  SOURCE_ARGS=()
else
  BENCH_PATH="${BENCH_PATH:-[[0,0],[0,160],[88,160]]}"
  SOURCE_ARGS=(--bvh "$BVH_DIR")
  [ -d "$BVH_DIR" ] || { echo "http_bench: no clip folder $BVH_DIR (set MOGRAPH_DATA or BVH_DIR)" >&2; exit 1; }
fi
BODY="{\"path\":${BENCH_PATH},\"deadline_ms\":${DEADLINE_MS}}"

[ -x "$MOGRAPH" ] || { echo "http_bench: no mograph binary at $MOGRAPH (set MOGRAPH=...)" >&2; exit 1; }
if ! command -v wrk >/dev/null 2>&1; then
  echo "http_bench: installing wrk (Debian package)" >&2
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get install -y wrk >/dev/null || { $SUDO apt-get update >/dev/null && $SUDO apt-get install -y wrk >/dev/null; }
fi

WORK="$(mktemp -d)"
SERVER_PID=""
cleanup() {
  if [ -n "$SERVER_PID" ] && kill -0 "$SERVER_PID" 2>/dev/null; then
    kill -TERM "$SERVER_PID" 2>/dev/null || true
    wait "$SERVER_PID" 2>/dev/null || true
  fi
  rm -rf "$WORK"
}
trap cleanup EXIT

"$MOGRAPH" serve --host 127.0.0.1 --port "$PORT" "${SOURCE_ARGS[@]}" --data-dir "$WORK/store" \
  --max-syntheses "$SERVE_SYNTHESES" --quiet 2>"$WORK/serve.log" &
SERVER_PID=$!
URL="http://127.0.0.1:$PORT"

echo "http_bench: waiting for the default graph (building from $BVH_DIR)..." >&2
start=$(date +%s)
while :; do
  if ! kill -0 "$SERVER_PID" 2>/dev/null; then
    echo "http_bench: server exited:" >&2; cat "$WORK/serve.log" >&2; exit 1
  fi
  status=$(curl -s "$URL/v1/graphs/default" 2>/dev/null | sed -n 's/.*"status":"\([a-z]*\)".*/\1/p' || true)
  [ "$status" = "ready" ] && break
  if [ "$status" = "failed" ]; then
    echo "http_bench: default graph failed:" >&2; curl -s "$URL/v1/graphs/default" >&2; exit 1
  fi
  [ $(( $(date +%s) - start )) -lt 900 ] || { echo "http_bench: timed out waiting for the graph" >&2; exit 1; }
  sleep 0.5
done
echo "http_bench: graph ready after $(( $(date +%s) - start )) s" >&2
curl -s "$URL/v1/graphs/default" | sed 's/"hygiene_findings":\[[^]]*\]/"hygiene_findings":[...]/' | head -c 600; echo

echo "== one request (headers) =="
curl -s -D - -o "$WORK/walk.bvh" -X POST "$URL/v1/graphs/default/synthesize" -d "$BODY" | grep -i '^x-mograph' || true
echo "walk.bvh: $(wc -c <"$WORK/walk.bvh") bytes"

cat >"$WORK/post.lua" <<LUA
wrk.method = "POST"
wrk.body = '$BODY'
wrk.headers["Content-Type"] = "application/json"
LUA

echo "== wrk -t$WRK_THREADS -c$WRK_CONNS -d$WRK_DURATION --latency (POST $BODY) =="
wrk -t"$WRK_THREADS" -c"$WRK_CONNS" -d"$WRK_DURATION" --timeout 30s --latency -s "$WORK/post.lua" \
  "$URL/v1/graphs/default/synthesize"

echo "== server metrics (synthesize) =="
curl -s "$URL/metrics" | grep -E 'route="/v1/graphs/\{id\}/synthesize"' | grep -E 'requests_total|_count|_sum' || true
