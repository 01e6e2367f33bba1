// Strict JSON reading for request bodies and metadata files: every value is
// checked for its type, every object for unknown fields, and every error names
// the field path the way a user wrote it ("params.fps: expected number, got
// string", "path[1][0]: expected number, got null", "params.fpz: unknown field").
// Errors have code kInvalidArgument. Numbers are always finite: JSON cannot carry
// NaN / inf, and a literal that overflows a double (1e400) is refused by the parser.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/result.h"

namespace mg::api {

using Json = nlohmann::json;

// Parses a whole request body (or metadata file) as one JSON value. Rejects
// malformed text ("body: malformed JSON at line 1, column 2: ..."), overflowing
// numbers and objects that repeat a field ("body: duplicate field 'path'").
// `what` names the document in messages ("body", "clips/x.json").
// Size and nesting are checked on the text before the document tree is built
// (CheckJsonShape), so a body of a million '[' costs no tree and no deep recursion.
struct JsonShapeLimits {
  int max_depth = 64;               // nested arrays / objects
  size_t max_elements = 2'000'000;  // values of any kind (an array counts, and each of its items)
};
Result<Json> ParseJson(std::string_view text, std::string_view what = "body", const JsonShapeLimits& shape = {});

// One pass over the text (strings skipped with their escapes): "body: JSON nested
// deeper than 64 levels at byte 129 (--json-max-depth)", "body: more than 2000000
// JSON values (--json-max-elements)". Malformed text is left to the parser.
Status CheckJsonShape(std::string_view text, std::string_view what, const JsonShapeLimits& shape);

// Serialises compactly (indent < 0) or pretty; invalid UTF-8 in strings (echoed user
// input) is replaced by U+FFFD instead of throwing.
std::string DumpJson(const Json& value, int indent = -1);

// "null", "boolean", "number", "string", "array", "object".
const char* JsonTypeName(const Json& value);

// "<path>: expected <expected>, got <type of value>" (kInvalidArgument).
Error TypeError(std::string_view path, std::string_view expected, const Json& value);
// "<path>: <message>" (kInvalidArgument).
Error FieldError(std::string_view path, std::string_view message);

// Value readers: `path` is the field path used in messages.
Status ReadNumber(const Json& value, std::string_view path, double* out);
// An integral number in [min, max] ("deadline_ms: expected integer, got 1.5",
// "frame: expected 0..2147483647, got -1").
Status ReadInt64(const Json& value, std::string_view path, long long min, long long max, long long* out);
Status ReadInt(const Json& value, std::string_view path, int min, int max, int* out);
Status ReadUint64(const Json& value, std::string_view path, uint64_t* out);
Status ReadBool(const Json& value, std::string_view path, bool* out);
Status ReadString(const Json& value, std::string_view path, std::string* out);
// A floor point [x, z]: an array of exactly two numbers.
Status ReadPoint2(const Json& value, std::string_view path, double* x, double* z);

// Reads the fields of one object, remembering which ones were asked for, so that
// Finish() can refuse the first field nobody asked for (a typo must not be
// ignored silently). Absent fields leave outputs untouched.
class ObjectReader {
 public:
  // Fails when `value` is not an object: "<path>: expected object, got array".
  // `path` is the object's own path ("" for the document root).
  static Result<ObjectReader> Make(const Json& value, std::string path);

  // The field's value or nullptr when absent; marks it as known either way.
  const Json* Find(std::string_view key);
  // Path of a field of this object: "params" + "fps" -> "params.fps"; "" + "fps" -> "fps".
  std::string FieldPath(std::string_view key) const;
  const std::string& path() const { return path_; }

  Status Number(std::string_view key, double* out);
  Status Int(std::string_view key, int min, int max, int* out);
  Status Int64(std::string_view key, long long min, long long max, long long* out);
  Status Uint64(std::string_view key, uint64_t* out);
  Status Bool(std::string_view key, bool* out);
  Status String(std::string_view key, std::string* out);
  // Absent: unchanged; present: must be a number (null is a type error).
  Status OptionalNumber(std::string_view key, std::optional<double>* out);

  // The first field of the object that no reader call named:
  // "params.fpz: unknown field (expected one of fps, window_s, ...)".
  Status Finish() const;

 private:
  ObjectReader(const Json* object, std::string path) : object_(object), path_(std::move(path)) {}
  const Json* object_;
  std::string path_;
  std::vector<std::string> known_;
};

// "<base>[<index>]".
std::string IndexPath(std::string_view base, size_t index);

}  // namespace mg::api
