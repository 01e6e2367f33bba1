// Log lines of the server (access log, build progress, store problems). One call =
// one line; the default sink writes "<UTC time> <line>\n" to stderr in one write so
// lines from request threads do not interleave.
#pragma once

#include <functional>
#include <string>
#include <string_view>

namespace mg::server {

using LogSink = std::function<void(std::string_view line)>;

void StderrLog(std::string_view line);

// Current UTC time, ISO 8601 with milliseconds: "2024-05-01T12:00:00.123Z".
std::string NowIso8601();

}  // namespace mg::server
