#!/usr/bin/env bash
# Fuzz the graph file parser (graph/graph_file.h ParseGraph + serialise round trip) with
# libFuzzer, ASan and UBSan. The target also parses each input with its payload size and
# checksums recomputed, so mutations reach the section parsers (see graph_file_fuzz.cc).
# Usage: fuzz/run_graph_fuzz.sh [SECONDS]      (default 60; not part of CI)
# Builds in $MOGRAPH_FUZZ_BUILD (default <repo>/build-fuzz) with clang++; installs clang and
# libclang-rt-14-dev (libFuzzer runtime) with apt-get when missing. Seeds are written at
# fuzz time by graph_file_seeds into <build>/graph_seeds (a real build of a shortened
# generated set, and a tiny hand-made graph), beside the committed inputs of
# fuzz/corpus_graph_file/ (regressions); new inputs go to <build>/graph_corpus,
# crashes to <build>/graph_artifacts/.
# Exit status: 0 when nothing was found, non-zero when the fuzzer reported a failure.
set -euo pipefail

seconds="${1:-60}"
source "$(dirname "${BASH_SOURCE[0]}")/fuzz_setup.sh"
ninja -C "$build" graph_file_fuzz graph_file_seeds

"$build/fuzz/graph_file_seeds" "$build/graph_seeds"

# Section tags and record keys help the fuzzer build plausible structure.
cat >"$build/graph.dict" <<'DICT'
"MOGRAPH\x00"
"PARM"
"SKEL"
"CLIP"
"TRAN"
"STAT"
"fps"
"window_s"
"threshold"
"mode"
"stage_names"
"stage_seconds"
"\x00\x00\x00\x00"
"\xff\xff\xff\xff"
"\xff\xff\xff\x7f"
"\x40\x42\x0f\x00"
"\x00\x00\x00\x80"
"\x00\x00\x00\x00\x00\x00\xf0\x7f"
"\x00\x00\x00\x00\x00\x00\xf8\x7f"
"\x00\x00\x00\x00\x00\x00\xf0\x3f"
DICT

mkdir -p "$build/graph_corpus" "$build/graph_artifacts"
# -rss_limit_mb / -malloc_limit_mb: ParseGraph bounds every count by the bytes left, so no
# input may need more than a small multiple of its size (inputs are <= 64 KiB).
exec "$build/fuzz/graph_file_fuzz" -max_total_time="$seconds" -rss_limit_mb=2048 -malloc_limit_mb=512 -timeout=10 \
  -max_len=65536 -print_final_stats=1 -dict="$build/graph.dict" -artifact_prefix="$build/graph_artifacts/" \
  "$build/graph_corpus" "$build/graph_seeds" "$root/fuzz/corpus_graph_file"
