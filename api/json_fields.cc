#include "api/json_fields.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>

#include "core/format.h"

namespace mg::api {
namespace {

struct DuplicateField : std::runtime_error {
  explicit DuplicateField(const std::string& key) : std::runtime_error(key) {}
};

// nlohmann messages start with "[json.exception.parse_error.101] "; users do not need it.
std::string StripExceptionPrefix(const char* what) {
  std::string s = what;
  if (!s.empty() && s[0] == '[') {
    const size_t close = s.find("] ");
    if (close != std::string::npos) s = s.substr(close + 2);
  }
  return s;
}

std::string Quote(std::string_view s) {
  std::string out = "'";
  for (char c : s.substr(0, 64)) out += (static_cast<unsigned char>(c) < 0x20) ? '?' : c;
  if (s.size() > 64) out += "...";
  return out + "'";
}

}  // namespace

namespace {

// Memory of a parsed document, glibc malloc on 64-bit libstdc++: a request of n
// bytes takes a chunk of max(32, n + 8 rounded up to 16).
constexpr size_t Chunk(size_t n) { return std::max<size_t>(32, (n + 8 + 15) & ~size_t{15}); }
// A std::string's own heap block (short strings live inside the object).
size_t StringHeap(size_t len) { return len > 15 ? Chunk(len + 1) : 0; }
constexpr size_t kArraySlot = 48;  // a value in an array: 16 bytes, x 3 while the vector doubles (old + new buffer)
constexpr size_t kTopSlot = 16;
// An object member: its std::map node (tree links 32 + key 32 + value 16 -> a 96
// byte chunk) and the key in the open object's duplicate-field set (32 + 32 -> 80).
constexpr size_t kMember = 96 + 80;
constexpr size_t kArray = Chunk(24), kObject = Chunk(48), kString = Chunk(32);

bool IsBlank(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }

// The JSON text scanner behind CheckJsonShape and JsonTreeBytes: values, depth
// and the estimated tree bytes (outside [skip_begin, skip_end)).
struct JsonScan {
  size_t values = 0;
  size_t tree_bytes = 0;
  bool too_deep = false;    // max_depth exceeded, first at byte deep_at
  size_t deep_at = 0;
  size_t too_many_at = 0;   // byte where max_elements was first exceeded (0: never)
};

JsonScan ScanJson(std::string_view text, size_t skip_begin, size_t skip_end, const JsonShapeLimits* shape) {
  JsonScan out;
  std::vector<char> open;  // '[' or '{' of every open container
  size_t longest_string = 0;
  bool in_value = false;  // inside a number / literal (counted once, at its first byte)
  const auto counted = [&](size_t i) { return i < skip_begin || i >= skip_end; };
  // The slot a value takes in its parent (object members are paid at their key).
  const auto slot = [&]() -> size_t { return open.empty() ? kTopSlot : open.back() == '[' ? kArraySlot : 0; };
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    switch (c) {
      case '"': {
        ++out.values;  // keys count too: an object of a million keys is a million values
        in_value = false;
        const size_t begin = i;
        for (++i; i < text.size() && text[i] != '"'; ++i)
          if (text[i] == '\\') ++i;
        const size_t len = i - begin - 1;  // as written: never less than the decoded string
        size_t k = i + 1;
        while (k < text.size() && IsBlank(text[k])) ++k;
        const bool key = !open.empty() && open.back() == '{' && k < text.size() && text[k] == ':';
        if (counted(begin)) {
          longest_string = std::max(longest_string, len);
          out.tree_bytes += key ? kMember + 2 * StringHeap(len) : slot() + kString + StringHeap(len);
        }
        break;
      }
      case '[':
      case '{':
        ++out.values;
        in_value = false;
        if (counted(i)) out.tree_bytes += slot() + (c == '[' ? kArray : kObject);
        open.push_back(c);
        if (shape && static_cast<int>(open.size()) > shape->max_depth) {
          out.too_deep = true;
          out.deep_at = i;
          return out;
        }
        break;
      case ']':
      case '}':
        if (!open.empty()) open.pop_back();
        in_value = false;
        break;
      case ',':
      case ':':
      case ' ':
      case '\t':
      case '\n':
      case '\r': in_value = false; break;
      default:
        if (!in_value) {
          ++out.values;
          if (counted(i)) out.tree_bytes += slot();
        }
        in_value = true;
    }
    if (shape && out.values > shape->max_elements) {
      out.too_many_at = i + 1;
      return out;
    }
  }
  // The lexer keeps two buffers as long as the longest string, grown by doubling: the
  // decoded token (a std::string: 15, 30, 60, ... bytes) and the raw token for error
  // messages (a std::vector<char>: 1, 2, 4, ...), its quotes included.
  if (longest_string > 0) {
    size_t decoded = 15, raw = 1;
    while (decoded < longest_string) decoded *= 2;
    while (raw < longest_string + 2) raw *= 2;
    out.tree_bytes += Chunk(decoded + 1) + Chunk(raw);
  }
  return out;
}

std::string Megabytes(double bytes) { return core::Fixed(bytes / (1 << 20), bytes >= (1 << 20) ? 0 : 2) + " MB"; }

}  // namespace

size_t JsonTreeBytes(std::string_view text, size_t skip_begin, size_t skip_end) {
  return ScanJson(text, skip_begin, skip_end, nullptr).tree_bytes;
}

Status CheckJsonShape(std::string_view text, std::string_view what, const JsonShapeLimits& shape, size_t skip_begin,
                      size_t skip_end) {
  const JsonScan scan = ScanJson(text, skip_begin, skip_end, &shape);
  if (scan.too_deep)
    return MakeError(ErrorCode::kInvalidArgument, std::string(what) + ": JSON nested deeper than " +
                                                      std::to_string(shape.max_depth) + " levels at byte " +
                                                      std::to_string(scan.deep_at) + " (--json-max-depth)");
  if (scan.too_many_at > 0)
    return MakeError(ErrorCode::kInvalidArgument, std::string(what) + ": more than " +
                                                      std::to_string(shape.max_elements) +
                                                      " JSON values (--json-max-elements)");
  const size_t skipped = skip_end > skip_begin ? std::min(skip_end, text.size()) - std::min(skip_begin, text.size()) : 0;
  const double budget = shape.max_tree_ratio * static_cast<double>(text.size() - skipped) +
                        static_cast<double>(shape.tree_allowance_bytes);
  if (static_cast<double>(scan.tree_bytes) > budget)
    return MakeError(ErrorCode::kInvalidArgument,
                     std::string(what) + ": its JSON document would take about " +
                         Megabytes(static_cast<double>(scan.tree_bytes)) + " in memory, more than " + core::General(shape.max_tree_ratio, 10) +
                         " x its " + Megabytes(static_cast<double>(text.size())) +
                         " (+ " + Megabytes(static_cast<double>(shape.tree_allowance_bytes)) +
                         "): too many small values or fields; send fewer");
  return Status::Ok();
}

std::optional<std::pair<size_t, size_t>> TopLevelFieldText(std::string_view text, std::string_view key) {
  size_t i = 0;
  const auto blanks = [&] {
    while (i < text.size() && IsBlank(text[i])) ++i;
  };
  // Past the string starting at text[i] ('"'); false when unterminated.
  const auto skip_string = [&] {
    for (++i; i < text.size() && text[i] != '"'; ++i)
      if (text[i] == '\\') ++i;
    if (i >= text.size()) return false;
    ++i;
    return true;
  };
  blanks();
  if (i >= text.size() || text[i] != '{') return std::nullopt;
  ++i;
  for (;;) {
    blanks();
    if (i >= text.size() || text[i] != '"') return std::nullopt;
    const size_t key_begin = i + 1;
    if (!skip_string()) return std::nullopt;
    const std::string_view name = text.substr(key_begin, i - 1 - key_begin);
    blanks();
    if (i >= text.size() || text[i] != ':') return std::nullopt;
    ++i;
    blanks();
    const size_t value_begin = i;
    int depth = 0;
    while (i < text.size()) {
      const char c = text[i];
      if (c == '"') {
        if (!skip_string()) return std::nullopt;
        if (depth == 0) break;
        continue;
      }
      if (c == '[' || c == '{') ++depth;
      if (c == ']' || c == '}') {
        if (depth == 0) break;  // the end of the top-level object
        if (--depth == 0) {
          ++i;
          break;
        }
      }
      if (depth == 0 && (c == ',' || IsBlank(c))) break;
      ++i;
    }
    if (depth != 0 || i == value_begin) return std::nullopt;
    if (name == key) return std::make_pair(value_begin, i);
    blanks();
    if (i >= text.size() || text[i] != ',') return std::nullopt;
    ++i;
  }
}

namespace {

// nlohmann SAX handler accepting exactly [[number, number], ...].
class PointPairsSax {
 public:
  explicit PointPairsSax(const std::function<void(double, double)>* emit) : emit_(emit) {}
  bool null() { return false; }
  bool boolean(bool) { return false; }
  bool number_integer(Json::number_integer_t v) { return Number(static_cast<double>(v)); }
  bool number_unsigned(Json::number_unsigned_t v) { return Number(static_cast<double>(v)); }
  bool number_float(Json::number_float_t v, const Json::string_t&) { return Number(v); }
  bool string(Json::string_t&) { return false; }
  bool binary(Json::binary_t&) { return false; }
  bool start_object(std::size_t) { return false; }
  bool key(Json::string_t&) { return false; }
  bool end_object() { return false; }
  bool start_array(std::size_t) {
    if (++depth_ > 2) return false;
    n_ = 0;
    return true;
  }
  bool end_array() {
    if (depth_-- == 2) {
      if (n_ != 2) return false;
      (*emit_)(xz_[0], xz_[1]);
    }
    return true;
  }
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception&) { return false; }

 private:
  bool Number(double v) {
    if (depth_ != 2 || n_ >= 2 || !std::isfinite(v)) return false;
    xz_[n_++] = v;
    return true;
  }
  const std::function<void(double, double)>* emit_;
  int depth_ = 0, n_ = 0;
  double xz_[2] = {0, 0};
};

}  // namespace

Result<bool> ReadPointPairsText(std::string_view text, std::string_view path, size_t max_points,
                                const std::function<void(size_t)>& reserve,
                                const std::function<void(double, double)>& emit) {
  size_t opens = 0;
  for (char c : text) {
    if (c == '[') {
      ++opens;
    } else if (!(IsBlank(c) || c == ']' || c == ',' || c == '-' || c == '+' || c == '.' || c == 'e' || c == 'E' ||
                 (c >= '0' && c <= '9'))) {
      return false;  // strings, objects, literals: the tree reader's business
    }
  }
  if (opens == 0) return false;
  if (opens - 1 > max_points)
    return FieldError(path, "expected at most " + std::to_string(max_points) + " points, got " + std::to_string(opens - 1));
  reserve(opens - 1);
  PointPairsSax sax(&emit);
  return Json::sax_parse(text.begin(), text.end(), &sax, nlohmann::detail::input_format_t::json, true);
}

Result<Json> ParseJson(std::string_view text, std::string_view what, const JsonShapeLimits& shape,
                       std::string_view skip_top_level) {
  const std::string where(what);
  std::optional<std::pair<size_t, size_t>> skip;
  if (!skip_top_level.empty()) skip = TopLevelFieldText(text, skip_top_level);
  MG_RETURN_IF_ERROR(CheckJsonShape(text, what, shape, skip ? skip->first : 0, skip ? skip->second : 0));
  const std::string skip_key = skip ? std::string(skip_top_level) : std::string();
  // Track the field names of every open object to refuse repeated fields (the
  // parser would keep the last one silently).
  std::vector<std::set<std::string>> open_objects;
  Json::parser_callback_t callback = [&open_objects, &skip_key](int depth, Json::parse_event_t event, Json& parsed) {
    switch (event) {
      case Json::parse_event_t::object_start: open_objects.emplace_back(); break;
      case Json::parse_event_t::object_end:
        if (!open_objects.empty()) open_objects.pop_back();
        break;
      case Json::parse_event_t::key:
        if (!open_objects.empty() && parsed.is_string()) {
          const std::string& key = parsed.get_ref<const std::string&>();
          if (!open_objects.back().insert(key).second) throw DuplicateField(key);
          // The skipped field: its value is parsed (syntax) but not kept.
          if (depth == 1 && !skip_key.empty() && key == skip_key) return false;
        }
        break;
      default: break;
    }
    return true;
  };
  try {
    return Json::parse(text.begin(), text.end(), callback, /*allow_exceptions=*/true, /*ignore_comments=*/false);
  } catch (const DuplicateField& e) {
    return MakeError(ErrorCode::kInvalidArgument, where + ": duplicate field " + Quote(e.what()));
  } catch (const Json::out_of_range& e) {
    // 406: a literal such as 1e400 overflows a double (JSON has no inf / NaN).
    return MakeError(ErrorCode::kInvalidArgument,
                     where + ": " + StripExceptionPrefix(e.what()) + " (numbers must be finite)");
  } catch (const Json::exception& e) {
    return MakeError(ErrorCode::kInvalidArgument, where + ": malformed JSON: " + StripExceptionPrefix(e.what()));
  }
}

std::string DumpJson(const Json& value, int indent) {
  return value.dump(indent, ' ', false, Json::error_handler_t::replace);
}

const char* JsonTypeName(const Json& value) {
  switch (value.type()) {
    case Json::value_t::null: return "null";
    case Json::value_t::boolean: return "boolean";
    case Json::value_t::number_integer:
    case Json::value_t::number_unsigned:
    case Json::value_t::number_float: return "number";
    case Json::value_t::string: return "string";
    case Json::value_t::array: return "array";
    case Json::value_t::object: return "object";
    default: return "binary";
  }
}

Error TypeError(std::string_view path, std::string_view expected, const Json& value) {
  return MakeFieldError(ErrorCode::kInvalidArgument, std::string(path),
                        "expected " + std::string(expected) + ", got " + JsonTypeName(value));
}

Error FieldError(std::string_view path, std::string_view message) {
  return MakeFieldError(ErrorCode::kInvalidArgument, std::string(path), std::string(message));
}

std::string IndexPath(std::string_view base, size_t index) {
  return std::string(base) + "[" + std::to_string(index) + "]";
}

Status ReadNumber(const Json& value, std::string_view path, double* out) {
  if (!value.is_number()) return TypeError(path, "number", value);
  const double v = value.get<double>();
  if (!std::isfinite(v)) return FieldError(path, "expected a finite number");
  *out = v;
  return Status::Ok();
}

Status ReadInt64(const Json& value, std::string_view path, long long min, long long max, long long* out) {
  if (!value.is_number()) return TypeError(path, "integer", value);
  long long v = 0;
  if (value.is_number_unsigned()) {
    const uint64_t u = value.get<uint64_t>();
    if (u > static_cast<uint64_t>(max))
      return FieldError(path, "expected " + std::to_string(min) + ".." + std::to_string(max) + ", got " +
                                  std::to_string(u));
    v = static_cast<long long>(u);
  } else if (value.is_number_integer()) {
    v = value.get<long long>();
  } else {
    const double d = value.get<double>();
    if (!std::isfinite(d) || d != std::floor(d)) return FieldError(path, "expected integer, got " + core::General(d, 10));
    if (d < static_cast<double>(min) || d > static_cast<double>(max))
      return FieldError(path, "expected " + std::to_string(min) + ".." + std::to_string(max) + ", got " + core::General(d, 10));
    v = static_cast<long long>(d);
  }
  if (v < min || v > max)
    return FieldError(path,
                      "expected " + std::to_string(min) + ".." + std::to_string(max) + ", got " + std::to_string(v));
  *out = v;
  return Status::Ok();
}

Status ReadInt(const Json& value, std::string_view path, int min, int max, int* out) {
  long long v = 0;
  MG_RETURN_IF_ERROR(ReadInt64(value, path, min, max, &v));
  *out = static_cast<int>(v);
  return Status::Ok();
}

Status ReadUint64(const Json& value, std::string_view path, uint64_t* out) {
  if (!value.is_number()) return TypeError(path, "non-negative integer", value);
  if (value.is_number_unsigned()) {
    *out = value.get<uint64_t>();
    return Status::Ok();
  }
  if (value.is_number_integer()) {
    const long long v = value.get<long long>();
    if (v < 0) return FieldError(path, "expected non-negative integer, got " + std::to_string(v));
    *out = static_cast<uint64_t>(v);
    return Status::Ok();
  }
  const double d = value.get<double>();
  if (!(d >= 0) || d != std::floor(d) || d >= 18446744073709551616.0)
    return FieldError(path, "expected non-negative integer, got " + core::General(d, 10));
  *out = static_cast<uint64_t>(d);
  return Status::Ok();
}

Status ReadBool(const Json& value, std::string_view path, bool* out) {
  if (!value.is_boolean()) return TypeError(path, "boolean", value);
  *out = value.get<bool>();
  return Status::Ok();
}

Status ReadString(const Json& value, std::string_view path, std::string* out) {
  if (!value.is_string()) return TypeError(path, "string", value);
  *out = value.get<std::string>();
  return Status::Ok();
}

Status ReadPoint2(const Json& value, std::string_view path, double* x, double* z) {
  if (!value.is_array()) return TypeError(path, "[x, z]", value);
  if (value.size() != 2)
    return FieldError(path, "expected [x, z] (2 numbers), got " + std::to_string(value.size()) + " values");
  MG_RETURN_IF_ERROR(ReadNumber(value[0], IndexPath(path, 0), x));
  MG_RETURN_IF_ERROR(ReadNumber(value[1], IndexPath(path, 1), z));
  return Status::Ok();
}

Result<ObjectReader> ObjectReader::Make(const Json& value, std::string path) {
  if (!value.is_object()) return TypeError(path.empty() ? "body" : path, "object", value);
  return ObjectReader(&value, std::move(path));
}

std::string ObjectReader::FieldPath(std::string_view key) const {
  return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
}

const Json* ObjectReader::Find(std::string_view key) {
  bool listed = false;
  for (const std::string& k : known_) listed = listed || k == key;
  if (!listed) known_.emplace_back(key);
  return Peek(key);
}

const Json* ObjectReader::Peek(std::string_view key) const {
  const auto it = object_->find(key);
  return it == object_->end() ? nullptr : &*it;
}

Status ObjectReader::Number(std::string_view key, double* out) {
  const Json* v = Find(key);
  return v ? ReadNumber(*v, FieldPath(key), out) : Status::Ok();
}

Status ObjectReader::Int(std::string_view key, int min, int max, int* out) {
  const Json* v = Find(key);
  return v ? ReadInt(*v, FieldPath(key), min, max, out) : Status::Ok();
}

Status ObjectReader::Int64(std::string_view key, long long min, long long max, long long* out) {
  const Json* v = Find(key);
  return v ? ReadInt64(*v, FieldPath(key), min, max, out) : Status::Ok();
}

Status ObjectReader::Uint64(std::string_view key, uint64_t* out) {
  const Json* v = Find(key);
  return v ? ReadUint64(*v, FieldPath(key), out) : Status::Ok();
}

Status ObjectReader::Bool(std::string_view key, bool* out) {
  const Json* v = Find(key);
  return v ? ReadBool(*v, FieldPath(key), out) : Status::Ok();
}

Status ObjectReader::String(std::string_view key, std::string* out) {
  const Json* v = Find(key);
  return v ? ReadString(*v, FieldPath(key), out) : Status::Ok();
}

Status ObjectReader::OptionalNumber(std::string_view key, std::optional<double>* out) {
  const Json* v = Find(key);
  if (!v) return Status::Ok();
  double d = 0;
  MG_RETURN_IF_ERROR(ReadNumber(*v, FieldPath(key), &d));
  *out = d;
  return Status::Ok();
}

Status ObjectReader::Finish() const {
  for (auto it = object_->begin(); it != object_->end(); ++it) {
    bool known = false;
    for (const std::string& k : known_) known = known || k == it.key();
    if (known) continue;
    std::string list;
    for (const std::string& k : known_) list += (list.empty() ? "" : ", ") + k;
    std::string key;  // echo the user's key safely: no control characters, bounded length
    for (char c : it.key().substr(0, 64)) key += (static_cast<unsigned char>(c) < 0x20) ? '?' : c;
    return FieldError(FieldPath(key), "unknown field" + (list.empty() ? std::string() : " (expected one of " + list + ")"));
  }
  return Status::Ok();
}

}  // namespace mg::api
