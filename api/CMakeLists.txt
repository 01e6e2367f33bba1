file(GLOB MOGRAPH_API_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(mograph_api ${MOGRAPH_API_SOURCES})
add_library(mograph::api ALIAS mograph_api)
target_link_libraries(mograph_api PUBLIC mograph::graph nlohmann_json::nlohmann_json PRIVATE fmt::fmt)
