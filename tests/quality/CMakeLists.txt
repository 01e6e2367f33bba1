# The quality targets of docs/quality.md on the real cmu/ clips (issue 15): the real
# build (the `mograph` binary), every named path and the 40-path suite, checked against
# the document's own targets table. Label `quality` (ctest -L quality).
add_executable(mograph_quality_tests ${CMAKE_CURRENT_SOURCE_DIR}/quality_targets_test.cc ${CMAKE_CURRENT_SOURCE_DIR}/../test_data.cc)
target_include_directories(mograph_quality_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(mograph_quality_tests PRIVATE mograph::graph GTest::gtest GTest::gtest_main Threads::Threads)
target_compile_definitions(mograph_quality_tests PRIVATE MOGRAPH_DEFAULT_DATA="${MOGRAPH_DEFAULT_DATA}"
  MOGRAPH_SOURCE_DIR="${PROJECT_SOURCE_DIR}" MOGRAPH_EXE="$<TARGET_FILE:mograph>")
add_dependencies(mograph_quality_tests mograph)
gtest_discover_tests(mograph_quality_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900 LABELS quality)
