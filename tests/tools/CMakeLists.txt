# CLI tests: run the built `mograph` binary as a user does (real processes), so
# they depend on the executable; its path reaches the test as MOGRAPH_EXE.
add_executable(mograph_tools_tests ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/cli_batch_test.cc ${CMAKE_CURRENT_SOURCE_DIR}/cli_shard_build_test.cc ${CMAKE_CURRENT_SOURCE_DIR}/../test_data.cc)
target_include_directories(mograph_tools_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(mograph_tools_tests PRIVATE mograph::api nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main)
target_compile_definitions(mograph_tools_tests PRIVATE MOGRAPH_DEFAULT_DATA="${MOGRAPH_DEFAULT_DATA}"
  MOGRAPH_EXE="$<TARGET_FILE:mograph>")
add_dependencies(mograph_tools_tests mograph)
gtest_discover_tests(mograph_tools_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 LABELS cli)
