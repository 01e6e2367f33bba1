file(GLOB MOGRAPH_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(mograph_core ${MOGRAPH_CORE_SOURCES})
add_library(mograph::core ALIAS mograph_core)
target_include_directories(mograph_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(mograph_core PUBLIC Eigen3::Eigen)
# fmt (core/format.h): each library that formats links it privately, so programs that
# only use the libraries (tests, benches) compile without its flags.
target_link_libraries(mograph_core PRIVATE fmt::fmt)
