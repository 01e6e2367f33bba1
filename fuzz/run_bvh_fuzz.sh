#!/usr/bin/env bash
# Fuzz the BVH reader (+ FormatBvh round trip) with libFuzzer, ASan and UBSan.
# Usage: fuzz/run_bvh_fuzz.sh [SECONDS]      (default 60; not part of CI)
# Builds in $MOGRAPH_FUZZ_BUILD (default <repo>/build-fuzz) with clang++; installs clang and libclang-rt-14-dev
# (libFuzzer runtime) with apt-get when missing. Seeds: fuzz/corpus/ (never modified);
# new inputs go to build-fuzz/bvh_corpus, crashes to build-fuzz/bvh_artifacts/.
# Exit status: 0 when nothing was found, non-zero when the fuzzer reported a failure.
set -euo pipefail

seconds="${1:-60}"
source "$(dirname "${BASH_SOURCE[0]}")/fuzz_setup.sh"
ninja -C "$build" bvh_reader_fuzz

# Keywords help the fuzzer get past the grammar quickly.
cat >"$build/bvh.dict" <<'DICT'
"HIERARCHY"
"ROOT "
"JOINT "
"End Site"
"OFFSET "
"CHANNELS "
"MOTION"
"Frames: "
"Frame Time: "
"Xposition"
"Yposition"
"Zposition"
"Xrotation"
"Yrotation"
"Zrotation"
"{"
"}"
"\x0d\x0a"
"\x0d"
"1e308"
"-0"
"nan"
DICT

mkdir -p "$build/bvh_corpus" "$build/bvh_artifacts"
# -rss_limit_mb: the reader's memory bound must keep every input well below this.
exec "$build/fuzz/bvh_reader_fuzz" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 -max_len=8192 \
  -print_final_stats=1 -dict="$build/bvh.dict" -artifact_prefix="$build/bvh_artifacts/" \
  "$build/bvh_corpus" "$root/fuzz/corpus"
