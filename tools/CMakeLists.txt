# The one `mograph` executable: CLI subcommands + `serve`.
file(GLOB MOGRAPH_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_executable(mograph ${MOGRAPH_CLI_SOURCES})
target_link_libraries(mograph PRIVATE mograph::server CLI11::CLI11 fmt::fmt)
