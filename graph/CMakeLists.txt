file(GLOB MOGRAPH_GRAPH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(mograph_graph ${MOGRAPH_GRAPH_SOURCES})
add_library(mograph::graph ALIAS mograph_graph)
target_link_libraries(mograph_graph PUBLIC mograph::core Boost::graph TBB::tbb PRIVATE flann::flann_cpp PNG::PNG Threads::Threads fmt::fmt)
