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
    target_compile_definitions(mograph_${lib}_tests PRIVATE MOGRAPH_DEFAULT_DATA="${MOGRAPH_DEFAULT_DATA}")
    gtest_discover_tests(mograph_${lib}_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
  endif()
endforeach()
