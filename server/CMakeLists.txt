file(GLOB MOGRAPH_SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)

# The web page, embedded at build time (server/web_page.h); re-generated when the page changes.
set(MOGRAPH_WEB_PAGE ${PROJECT_SOURCE_DIR}/clients/web/index.html)
set(MOGRAPH_WEB_PAGE_CC ${CMAKE_CURRENT_BINARY_DIR}/web_page_data.cc)
add_custom_command(
  OUTPUT ${MOGRAPH_WEB_PAGE_CC}
  COMMAND ${CMAKE_COMMAND} -DINPUT=${MOGRAPH_WEB_PAGE} -DOUTPUT=${MOGRAPH_WEB_PAGE_CC} -DSYMBOL=WebPageHtml
          -DNAMESPACE=mg::server -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_file.cmake
  DEPENDS ${MOGRAPH_WEB_PAGE} ${CMAKE_CURRENT_SOURCE_DIR}/embed_file.cmake
  COMMENT "Embedding clients/web/index.html"
  VERBATIM)

add_library(mograph_server ${MOGRAPH_SERVER_SOURCES} ${MOGRAPH_WEB_PAGE_CC})
add_library(mograph::server ALIAS mograph_server)
target_link_libraries(mograph_server PUBLIC mograph::api PkgConfig::HTTPLIB Threads::Threads PRIVATE fmt::fmt)
