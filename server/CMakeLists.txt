file(GLOB MOGRAPH_SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(mograph_server ${MOGRAPH_SERVER_SOURCES})
add_library(mograph::server ALIAS mograph_server)
target_link_libraries(mograph_server PUBLIC mograph::api PkgConfig::HTTPLIB Threads::Threads)
