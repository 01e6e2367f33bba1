# libFuzzer targets (MOGRAPH_BUILD_FUZZ=ON). Needs clang; not part of CI.
# Configure a separate build, e.g. (fuzz/run_bvh_fuzz.sh and run_graph_fuzz.sh do this):
#   cmake -S . -B build-fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++ \
#         -DMOGRAPH_BUILD_FUZZ=ON -DMOGRAPH_BUILD_TESTS=OFF
#   ninja -C build-fuzz bvh_reader_fuzz graph_file_fuzz graph_file_seeds
# mograph_core and mograph_graph are instrumented for coverage (fuzzer-no-link) and ASan + UBSan, so this
# build's libraries are only meant for the fuzz targets.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "MOGRAPH_BUILD_FUZZ needs clang: configure with -DCMAKE_CXX_COMPILER=clang++")
endif()

set(MOGRAPH_FUZZ_SANITIZERS -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
target_compile_options(mograph_core PRIVATE -fsanitize=fuzzer-no-link ${MOGRAPH_FUZZ_SANITIZERS})

add_executable(bvh_reader_fuzz bvh_reader_fuzz.cc)
target_link_libraries(bvh_reader_fuzz PRIVATE mograph::core)
target_compile_options(bvh_reader_fuzz PRIVATE -fsanitize=fuzzer ${MOGRAPH_FUZZ_SANITIZERS})
target_link_options(bvh_reader_fuzz PRIVATE -fsanitize=fuzzer ${MOGRAPH_FUZZ_SANITIZERS})

# Graph files (graph/graph_file.h ParseGraph). fuzz/run_graph_fuzz.sh builds both and
# writes the seeds with graph_file_seeds before fuzzing.
target_compile_options(mograph_graph PRIVATE -fsanitize=fuzzer-no-link ${MOGRAPH_FUZZ_SANITIZERS})

add_executable(graph_file_fuzz graph_file_fuzz.cc)
target_link_libraries(graph_file_fuzz PRIVATE mograph::graph)
target_compile_options(graph_file_fuzz PRIVATE -fsanitize=fuzzer ${MOGRAPH_FUZZ_SANITIZERS})
target_link_options(graph_file_fuzz PRIVATE -fsanitize=fuzzer ${MOGRAPH_FUZZ_SANITIZERS})

# Seed writer: an ordinary program (no libFuzzer main) on the same instrumented libraries.
add_executable(graph_file_seeds graph_file_seeds.cc)
target_link_libraries(graph_file_seeds PRIVATE mograph::graph)
target_compile_options(graph_file_seeds PRIVATE -fsanitize=fuzzer-no-link ${MOGRAPH_FUZZ_SANITIZERS})
target_link_options(graph_file_seeds PRIVATE -fsanitize=fuzzer-no-link ${MOGRAPH_FUZZ_SANITIZERS})

# JSON request bodies (api/: synthesize and graph-build requests). fuzz/run_json_fuzz.sh.
target_compile_options(mograph_api PRIVATE -fsanitize=fuzzer-no-link ${MOGRAPH_FUZZ_SANITIZERS})
foreach(target synthesize_request_fuzz graph_request_fuzz)
  add_executable(${target} ${target}.cc)
  target_link_libraries(${target} PRIVATE mograph::api)
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer ${MOGRAPH_FUZZ_SANITIZERS})
  target_link_options(${target} PRIVATE -fsanitize=fuzzer ${MOGRAPH_FUZZ_SANITIZERS})
endforeach()
