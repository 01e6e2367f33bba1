// Which input of `mograph synth` an error came from, for its one-line message
// (cli_synth.cc). Header-only, so that the CLI tests check it directly.
#pragma once

#include <string>
#include <string_view>

#include "core/result.h"

namespace mg::cli {

// The inputs synth names in its messages (empty: not given).
struct SynthInputs {
  std::string path;                 // --path PATH.json
  std::string start;                // --start CLIP[:...]
  std::string constraints;          // --constraints C.json
  bool constraints_object = false;  // C.json is the request's "constraints" object, not a whole body
};

// The request field's top-level member: "constraints" of
// "constraints.poses[0].time_s", "path" of "path[3]"; empty for an error about
// no one field.
inline std::string_view TopLevelField(std::string_view field) { return field.substr(0, field.find_first_of(".[")); }

// The message of `e` prefixed with the input it came from, decided by
// Error::field (never by the message's text): the path file for "path" fields,
// --start for "start" ones, the constraints file for the rest (and for errors
// about no one field); without that file, "synth: " + the message. In the
// constraints-object form the file's fields are the object's own:
// "constraints.poses[0].time_s" is that file's "poses[0].time_s".
inline std::string AttributeError(const Error& e, const SynthInputs& in) {
  const std::string_view top = TopLevelField(e.field);
  if (top == "path" && !in.path.empty()) return "synth: " + in.path + ": " + e.message;
  if (top == "start" && !in.start.empty()) return "synth: --start " + in.start + ": " + e.message;
  if (in.constraints.empty()) return "synth: " + e.message;
  if (in.constraints_object && top == "constraints") {
    const std::string own = e.field.size() > top.size() + 1 ? e.field.substr(top.size() + 1) : "";
    return "synth: " + in.constraints + ": " + (own.empty() ? e.detail : own + ": " + e.detail);
  }
  return "synth: " + in.constraints + ": " + e.message;
}

}  // namespace mg::cli
