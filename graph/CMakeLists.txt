file(GLOB MOGRAPH_GRAPH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(mograph_graph ${MOGRAPH_GRAPH_SOURCES})
add_library(mograph::graph ALIAS mograph_graph)
target_link_libraries(mograph_graph PUBLIC mograph::core Boost::graph TBB::tbb PRIVATE flann::flann_cpp PNG::PNG Threads::Threads fmt::fmt)
# The distance kernel's SIMD paths must give Eigen's bits: a multiply and an add stay two
# roundings (GCC fuses them by default wherever the target has FMA, as AVX-512 does).
set_source_files_properties(distance_kernel.cc PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
