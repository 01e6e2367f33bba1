#include "api/json_fields.h"

#include <cmath>
#include <set>
#include <sstream>
#include <stdexcept>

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

std::string Num(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

std::string Quote(std::string_view s) {
  std::string out = "'";
  for (char c : s.substr(0, 64)) out += (static_cast<unsigned char>(c) < 0x20) ? '?' : c;
  if (s.size() > 64) out += "...";
  return out + "'";
}

}  // namespace

Status CheckJsonShape(std::string_view text, std::string_view what, const JsonShapeLimits& shape) {
  int depth = 0;
  size_t values = 0;
  bool in_value = false;  // inside a number / literal (counted once, at its first byte)
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    switch (c) {
      case '"': {
        ++values;  // keys count too: an object of a million keys is a million values
        in_value = false;
        for (++i; i < text.size() && text[i] != '"'; ++i)
          if (text[i] == '\\') ++i;
        break;
      }
      case '[':
      case '{':
        ++values;
        in_value = false;
        if (++depth > shape.max_depth)
          return MakeError(ErrorCode::kInvalidArgument, std::string(what) + ": JSON nested deeper than " +
                                                            std::to_string(shape.max_depth) + " levels at byte " +
                                                            std::to_string(i) + " (--json-max-depth)");
        break;
      case ']':
      case '}':
        --depth;
        in_value = false;
        break;
      case ',':
      case ':':
      case ' ':
      case '\t':
      case '\n':
      case '\r': in_value = false; break;
      default:
        if (!in_value) ++values;
        in_value = true;
    }
    if (values > shape.max_elements)
      return MakeError(ErrorCode::kInvalidArgument, std::string(what) + ": more than " +
                                                        std::to_string(shape.max_elements) +
                                                        " JSON values (--json-max-elements)");
  }
  return Status::Ok();
}

Result<Json> ParseJson(std::string_view text, std::string_view what, const JsonShapeLimits& shape) {
  const std::string where(what);
  MG_RETURN_IF_ERROR(CheckJsonShape(text, what, shape));
  // Track the field names of every open object to refuse repeated fields (the
  // parser would keep the last one silently).
  std::vector<std::set<std::string>> open_objects;
  Json::parser_callback_t callback = [&open_objects](int /*depth*/, Json::parse_event_t event, Json& parsed) {
    switch (event) {
      case Json::parse_event_t::object_start: open_objects.emplace_back(); break;
      case Json::parse_event_t::object_end:
        if (!open_objects.empty()) open_objects.pop_back();
        break;
      case Json::parse_event_t::key:
        if (!open_objects.empty() && parsed.is_string()) {
          const std::string& key = parsed.get_ref<const std::string&>();
          if (!open_objects.back().insert(key).second) throw DuplicateField(key);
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
  return MakeError(ErrorCode::kInvalidArgument,
                   std::string(path) + ": expected " + std::string(expected) + ", got " + JsonTypeName(value));
}

Error FieldError(std::string_view path, std::string_view message) {
  return MakeError(ErrorCode::kInvalidArgument, std::string(path) + ": " + std::string(message));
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
    if (!std::isfinite(d) || d != std::floor(d)) return FieldError(path, "expected integer, got " + Num(d));
    if (d < static_cast<double>(min) || d > static_cast<double>(max))
      return FieldError(path, "expected " + std::to_string(min) + ".." + std::to_string(max) + ", got " + Num(d));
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
    return FieldError(path, "expected non-negative integer, got " + Num(d));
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
