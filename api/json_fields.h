// Strict JSON reading for request bodies and metadata files: every value is
// checked for its type, every object for unknown fields, and every error names
// the field path the way a user wrote it ("params.fps: expected number, got
// string", "path[1][0]: expected number, got null", "params.fpz: unknown field").
// Errors have code kInvalidArgument. Numbers are always finite: JSON cannot carry
// NaN / inf, and a literal that overflows a double (1e400) is refused by the parser.
#pragma once

#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/result.h"

namespace mg::api {

using Json = nlohmann::json;

// Parses a whole request body (or metadata file) as one JSON value. Rejects
// malformed text ("body: malformed JSON at line 1, column 2: ..."), overflowing
// numbers and objects that repeat a field ("body: duplicate field 'path'").
// `what` names the document in messages ("body", "clips/x.json").
// Size, nesting and the memory of the document tree are checked on the text
// before the tree is built (CheckJsonShape), so a body of a million '[' costs no
// tree and no deep recursion, and no body makes a tree of more than
// max_tree_ratio x its size (+ tree_allowance_bytes).
struct JsonShapeLimits {
  int max_depth = 64;               // nested arrays / objects
  size_t max_elements = 2'000'000;  // values of any kind (an array counts, and each of its items)
  // The parse's peak memory (nlohmann's tree, the parser's buffers, the
  // duplicate-field sets), estimated from the text by JsonTreeBytes, at most this
  // many times the text's size plus the allowance.
  double max_tree_ratio = 4;
  size_t tree_allowance_bytes = size_t{1} << 20;
};
// `skip_top_level` (may be empty): a field of the top-level object left out of the
// tree (its value is still checked for syntax; a repeat of the field is still
// refused); the caller reads it from the text (TopLevelFieldText). Its bytes do
// not count towards the tree budget.
Result<Json> ParseJson(std::string_view text, std::string_view what = "body", const JsonShapeLimits& shape = {},
                       std::string_view skip_top_level = {});

// One pass over the text (strings skipped with their escapes): "body: JSON nested
// deeper than 64 levels at byte 129 (--json-max-depth)", "body: more than 2000000
// JSON values (--json-max-elements)", "body: its JSON document would take about
// 41 MB in memory, more than 4 x its 2 MB (+ 1 MB) ...". Malformed text is left to
// the parser. Bytes in [skip_begin, skip_end) count for depth and values but not
// for the tree estimate.
Status CheckJsonShape(std::string_view text, std::string_view what, const JsonShapeLimits& shape,
                      size_t skip_begin = 0, size_t skip_end = 0);

// An upper estimate of the bytes parsing `text` allocates at its peak (glibc
// malloc chunks of nlohmann's values, containers, object members and strings, the
// lexer's token buffer, the duplicate-field sets), outside [skip_begin, skip_end).
size_t JsonTreeBytes(std::string_view text, size_t skip_begin = 0, size_t skip_end = 0);

// The text of the value of field `key` of the top-level object (the first one if
// repeated), as offsets [begin, end) into `text`; nullopt when the document is
// not an object, has no such field (keys are compared as written, escapes
// included) or is malformed before it.
std::optional<std::pair<size_t, size_t>> TopLevelFieldText(std::string_view text, std::string_view key);

// A JSON array of [x, z] number pairs read straight from its text (no tree):
// reserve(n) once with the number of pairs, then emit(x, z) for each. False when
// the text is anything else (another shape, malformed, a number that overflows;
// what was emitted is to be dropped), for the caller to read it through the tree
// with its usual messages; more than max_points pairs -> the error
// "<path>: expected at most N points, got M".
Result<bool> ReadPointPairsText(std::string_view text, std::string_view path, size_t max_points,
                                const std::function<void(size_t)>& reserve,
                                const std::function<void(double, double)>& emit);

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
  // The field's value or nullptr when absent, without marking it as known.
  const Json* Peek(std::string_view key) const;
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
