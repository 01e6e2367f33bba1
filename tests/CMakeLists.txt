include(GoogleTest)
# One test executable per library folder; every *_test.cc in it is picked up.
# Tests find the real clips through MOGRAPH_DATA (default: ../shared/data/bvh next to the repo).
get_filename_component(MOGRAPH_DEFAULT_DATA "${PROJECT_SOURCE_DIR}/../shared/data/bvh" ABSOLUTE)
foreach(lib core graph api server)
  file(GLOB tests_${lib} CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${lib}/*_test.cc)
  if(tests_${lib})
    add_executable(mograph_${lib}_tests ${tests_${lib}} ${CMAKE_CURRENT_SOURCE_DIR}/test_data.cc)
    target_include_directories(mograph_${lib}_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_libraries(mograph_${lib}_tests PRIVATE mograph::${lib} GTest::gtest GTest::gtest_main)
    target_compile_definitions(mograph_${lib}_tests PRIVATE MOGRAPH_DEFAULT_DATA="${MOGRAPH_DEFAULT_DATA}"
                               MOGRAPH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    gtest_discover_tests(mograph_${lib}_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
  endif()
endforeach()

# Interop (tests/interop, docs/interop.md): our BVH files as Blender's importer and three.js's
# BVHLoader read them. Each test skips itself, saying why, when its tool is missing;
# scripts/interop.sh installs both and runs them. Label `interop` (ctest -L / -LE interop).
add_executable(mograph_interop_tests ${CMAKE_CURRENT_SOURCE_DIR}/interop/interop_test.cc ${CMAKE_CURRENT_SOURCE_DIR}/test_data.cc)
target_include_directories(mograph_interop_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mograph_interop_tests PRIVATE mograph::graph nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main)
target_compile_definitions(mograph_interop_tests PRIVATE MOGRAPH_DEFAULT_DATA="${MOGRAPH_DEFAULT_DATA}"
  MOGRAPH_INTEROP_SCRIPTS="${CMAKE_CURRENT_SOURCE_DIR}/interop" MOGRAPH_EXE="$<TARGET_FILE:mograph>")
add_dependencies(mograph_interop_tests mograph)
gtest_discover_tests(mograph_interop_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900 LABELS interop)

# Hostile-client tests (tests/hostile, issue 12): a real server on an ephemeral
# loopback port, raw sockets, short timeouts. Label `hostile` (ctest -L hostile).
# serve_sigterm_test.cc runs the `mograph` binary (MOGRAPH_EXE) and stops it with SIGTERM.
add_executable(mograph_hostile_tests ${CMAKE_CURRENT_SOURCE_DIR}/hostile/http_hostile_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/hostile/serve_sigterm_test.cc ${CMAKE_CURRENT_SOURCE_DIR}/hostile/hostile_requests_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/test_data.cc)
target_include_directories(mograph_hostile_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mograph_hostile_tests PRIVATE mograph::server GTest::gtest GTest::gtest_main)
target_compile_definitions(mograph_hostile_tests PRIVATE MOGRAPH_DEFAULT_DATA="${MOGRAPH_DEFAULT_DATA}"
  MOGRAPH_EXE="$<TARGET_FILE:mograph>")
add_dependencies(mograph_hostile_tests mograph)
gtest_discover_tests(mograph_hostile_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120 LABELS hostile)

# CLI tests (tests/tools): the `mograph` binary run as real processes.
add_subdirectory(tools)

# The quality targets of docs/quality.md on the real data (tests/quality).
add_subdirectory(quality)

# deploy/ (tests/deploy): the Kubernetes manifests' wiring.
add_subdirectory(deploy)

# README.md and docs/api.md examples against a live server (tests/docs).
add_subdirectory(docs)

# The libFuzzer targets' own checks on their committed seeds, in every test pass and
# with gcc (fuzz/corpus_driver.cc supplies main); label `fuzz`. Fuzzing proper needs
# clang: fuzz/run_*_fuzz.sh.
set(MOGRAPH_FUZZ_DIR ${PROJECT_SOURCE_DIR}/fuzz)
foreach(spec bvh_reader,core,corpus synthesize_request,api,corpus_synthesize graph_request,api,corpus_graph_request
             graph_file,graph,-)
  string(REPLACE "," ";" parts ${spec})
  list(GET parts 0 name)
  list(GET parts 1 lib)
  list(GET parts 2 seeds)
  add_executable(${name}_corpus ${MOGRAPH_FUZZ_DIR}/${name}_fuzz.cc ${MOGRAPH_FUZZ_DIR}/corpus_driver.cc)
  target_link_libraries(${name}_corpus PRIVATE mograph::${lib})
  if(NOT seeds STREQUAL "-")
    add_test(NAME fuzz_corpus_${name} COMMAND ${name}_corpus ${MOGRAPH_FUZZ_DIR}/${seeds})
    set_tests_properties(fuzz_corpus_${name} PROPERTIES LABELS fuzz TIMEOUT 120)
  endif()
endforeach()
# Graph-file seeds are written by a program (a real build), then run, with the
# committed regression inputs (fuzz/corpus_graph_file/).
add_executable(graph_file_seeds_corpus ${MOGRAPH_FUZZ_DIR}/graph_file_seeds.cc)
target_link_libraries(graph_file_seeds_corpus PRIVATE mograph::graph)
add_test(NAME fuzz_corpus_graph_file
         COMMAND sh -c "rm -rf \"$0\" && \"$1\" \"$0\" && \"$2\" \"$0\" \"$3\""
                 ${CMAKE_CURRENT_BINARY_DIR}/graph_file_seeds $<TARGET_FILE:graph_file_seeds_corpus>
                 $<TARGET_FILE:graph_file_corpus> ${MOGRAPH_FUZZ_DIR}/corpus_graph_file)
set_tests_properties(fuzz_corpus_graph_file PROPERTIES LABELS fuzz TIMEOUT 300)
