#!/usr/bin/env bash
# Fuzz the JSON request parsers with libFuzzer, ASan and UBSan.
# Usage: fuzz/run_json_fuzz.sh synthesize|graph [SECONDS]     (default 60; not part of CI)
#   synthesize: api::ParseSynthesizeRequest (POST /v1/graphs/{id}/synthesize), seeds fuzz/corpus_synthesize/
#   graph:      api::ParseGraphCreateRequest (POST /v1/graphs),              seeds fuzz/corpus_graph_request/
# Builds in $MOGRAPH_FUZZ_BUILD (default <repo>/build-fuzz) like the other run scripts. Seeds are never
# modified; new inputs go to build-fuzz/synthesize_corpus or graph_request_corpus, crashes to
# build-fuzz/synthesize_artifacts/ or graph_request_artifacts/.
set -euo pipefail

which="${1:?usage: run_json_fuzz.sh synthesize|graph [SECONDS]}"
seconds="${2:-60}"
case "$which" in
  synthesize) target=synthesize_request_fuzz; seeds=corpus_synthesize; out=synthesize ;;
  # Not "graph": run_graph_fuzz.sh (graph files) keeps its corpus in <build>/graph_corpus.
  graph) target=graph_request_fuzz; seeds=corpus_graph_request; out=graph_request ;;
  *) echo "run_json_fuzz.sh: expected synthesize or graph, got '$which'" >&2; exit 2 ;;
esac
source "$(dirname "${BASH_SOURCE[0]}")/fuzz_setup.sh"
ninja -C "$build" "$target"

cat >"$build/json.dict" <<'DICT'
"{"
"}"
"["
"]"
":"
","
"\""
"null"
"true"
"false"
"1e308"
"-1e308"
"1e400"
"-0"
"\"path\""
"\"start\""
"\"clip\""
"\"frame\""
"\"start_position\""
"\"start_heading_rad\""
"\"seed\""
"\"constraints\""
"\"poses\""
"\"locations\""
"\"position\""
"\"time_s\""
"\"tolerance_s\""
"\"tolerance\""
"\"facing_rad\""
"\"facing_tolerance_rad\""
"\"duration_s\""
"\"bvh\""
"\"fps\""
"\"deadline_ms\""
"\"max_expansions\""
"\"horizon_s\""
"\"commit_s\""
"\"foot_cleanup\""
"\"format\""
"\"precision\""
"\"name\""
"\"clips\""
"\"params\""
"\"window_s\""
"\"threshold\""
"\"auto\""
"\"contacts\""
"\"mode\""
"\"dense\""
"\"candidates\""
"\"dense_limit_frames\""
"\"knn\""
"\"min_clip_frames\""
"\"trim_hygiene\""
"\"image_size\""
"HIERARCHY\\nROOT "
"\\nMOTION\\nFrames: "
DICT

mkdir -p "$build/${out}_corpus" "$build/${out}_artifacts"
exec "$build/fuzz/$target" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 -max_len=16384 \
  -print_final_stats=1 -dict="$build/json.dict" -artifact_prefix="$build/${out}_artifacts/" \
  "$build/${out}_corpus" "$root/fuzz/$seeds"
