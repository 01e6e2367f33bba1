// The browser front-end (clients/web/index.html), embedded in the binary at build time
// (server/CMakeLists.txt runs server/embed_file.cmake), so `mograph serve` answers it at
// GET / and GET /index.html with no files to install. Served over HTTP the page calls the
// API with relative URLs (its own origin); opened from disk it calls http://127.0.0.1:8080.
#pragma once

#include <string_view>

namespace mg::server {

// The page's exact bytes (UTF-8 HTML), valid for the life of the program.
std::string_view WebPageHtml();

}  // namespace mg::server
