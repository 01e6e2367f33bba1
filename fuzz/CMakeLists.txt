# libFuzzer targets (MOGRAPH_BUILD_FUZZ=ON). Needs clang; not part of CI.
# Configure a separate build, e.g. (fuzz/run_bvh_fuzz.sh does this):
#   cmake -S . -B build-fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++ \
#         -DMOGRAPH_BUILD_FUZZ=ON -DMOGRAPH_BUILD_TESTS=OFF
#   ninja -C build-fuzz bvh_reader_fuzz
# mograph_core is instrumented for coverage (fuzzer-no-link) and ASan + UBSan, so this
# build's core library is only meant for the fuzz targets.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "MOGRAPH_BUILD_FUZZ needs clang: configure with -DCMAKE_CXX_COMPILER=clang++")
endif()

set(MOGRAPH_FUZZ_SANITIZERS -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
target_compile_options(mograph_core PRIVATE -fsanitize=fuzzer-no-link ${MOGRAPH_FUZZ_SANITIZERS})

add_executable(bvh_reader_fuzz bvh_reader_fuzz.cc)
target_link_libraries(bvh_reader_fuzz PRIVATE mograph::core)
target_compile_options(bvh_reader_fuzz PRIVATE -fsanitize=fuzzer ${MOGRAPH_FUZZ_SANITIZERS})
target_link_options(bvh_reader_fuzz PRIVATE -fsanitize=fuzzer ${MOGRAPH_FUZZ_SANITIZERS})
