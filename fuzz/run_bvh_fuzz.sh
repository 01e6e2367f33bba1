#!/usr/bin/env bash
# Fuzz the BVH reader (+ FormatBvh round trip) with libFuzzer, ASan and UBSan.
# Usage: fuzz/run_bvh_fuzz.sh [SECONDS]      (default 60; not part of CI)
# Builds in <repo>/build-fuzz with clang++; installs clang and libclang-rt-14-dev
# (libFuzzer runtime) with apt-get when missing. Seeds: fuzz/corpus/ (never modified);
# new inputs go to build-fuzz/bvh_corpus, crashes to build-fuzz/bvh_artifacts/.
# Exit status: 0 when nothing was found, non-zero when the fuzzer reported a failure.
set -euo pipefail

seconds="${1:-60}"
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$root/build-fuzz"

have_fuzzer_runtime() {
  compgen -G "/usr/lib/llvm-*/lib/clang/*/lib/linux/libclang_rt.fuzzer-x86_64.a" >/dev/null
}
packages=()
command -v clang++ >/dev/null 2>&1 || packages+=(clang)
have_fuzzer_runtime || packages+=(libclang-rt-14-dev)
if ((${#packages[@]})); then
  sudo=""
  if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
  echo "installing: ${packages[*]}"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${packages[@]}"
fi

mkdir -p "$build"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++ \
  -DMOGRAPH_BUILD_FUZZ=ON -DMOGRAPH_BUILD_TESTS=OFF >"$build/configure.log" 2>&1 ||
  { cat "$build/configure.log"; exit 1; }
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
