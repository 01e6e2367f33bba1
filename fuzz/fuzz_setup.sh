# Shared set-up of the fuzz run scripts (sourced, not run): sets $root and $build
# ($MOGRAPH_FUZZ_BUILD, default <repo>/build-fuzz), installs clang and the libFuzzer
# runtime (libclang-rt-14-dev) with apt-get when missing, and configures $build with
# clang++ and -DMOGRAPH_BUILD_FUZZ=ON (the configure log is printed on failure).
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${MOGRAPH_FUZZ_BUILD:-$root/build-fuzz}"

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
# -O1 -gline-tables-only (libFuzzer's own recommendation): ASan + UBSan at -O2 -g took
# over a minute per object on the shared 2-core machine and the build never finished in
# a session; line tables are all the sanitizers' reports need. ccache when installed.
launcher=()
if command -v ccache >/dev/null 2>&1; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++ \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only -DNDEBUG" "${launcher[@]}" \
  -DMOGRAPH_BUILD_FUZZ=ON -DMOGRAPH_BUILD_TESTS=OFF >"$build/configure.log" 2>&1 ||
  { cat "$build/configure.log"; exit 1; }
