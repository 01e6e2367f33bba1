# Benchmarks (Google Benchmark): one executable per bench/*_bench.cc, named after the
# file (distance_bench.cc -> distance_bench). They read the real clips through
# MOGRAPH_DATA (default: ../shared/data/bvh next to the repository), build their
# databases with the build's own stages (graph/build_stages.h) and may use the
# header-only test helpers in tests/.
find_package(benchmark REQUIRED)
get_filename_component(MOGRAPH_BENCH_DATA "${PROJECT_SOURCE_DIR}/../shared/data/bvh" ABSOLUTE)
file(GLOB MOGRAPH_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cc)
foreach(src ${MOGRAPH_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_link_libraries(${name} PRIVATE mograph::graph benchmark::benchmark Threads::Threads)
  target_compile_definitions(${name} PRIVATE MOGRAPH_DEFAULT_DATA="${MOGRAPH_BENCH_DATA}")
endforeach()
target_link_libraries(session_bench PRIVATE mograph::server)  # server/session_store.h
# relayout_bench --tools blender,three: Blender and three.js through the interop scripts
# (tests/interop/interop_tools.h).
target_link_libraries(relayout_bench PRIVATE nlohmann_json::nlohmann_json)
target_compile_definitions(relayout_bench PRIVATE MOGRAPH_INTEROP_SCRIPTS="${PROJECT_SOURCE_DIR}/tests/interop")
