#include "api/build_params_json.h"

#include <type_traits>

namespace mg::api {
namespace {

// "auto, dense or candidates" from a list of values and their names.
template <class E, size_t N>
std::string OneOf(const E (&values)[N], const char* (*name)(E)) {
  std::string out;
  for (size_t i = 0; i < N; ++i) out += std::string(i == 0 ? "" : i + 1 == N ? " or " : ", ") + name(values[i]);
  return out;
}

constexpr core::UpAxis kUpAxes[] = {core::UpAxis::kAuto, core::UpAxis::kY, core::UpAxis::kZ};

const char* ModeName(graph::BuildMode m) { return graph::BuildModeName(m); }
const char* UpName(core::UpAxis u) { return core::UpAxisName(u); }
std::optional<core::UpAxis> ParseUp(std::string_view s) { return core::ParseUpAxis(s); }

// Reads a field named by its value list: "params.mode: expected auto, dense or candidates, got 'fast'".
template <class E, size_t N>
Status ReadEnum(ObjectReader& r, const char* key, const E (&values)[N], const char* (*name)(E),
                std::optional<E> (*parse)(std::string_view), E* out) {
  const Json* v = r.Find(key);
  if (!v) return Status::Ok();
  std::string s;
  MG_RETURN_IF_ERROR(ReadString(*v, r.FieldPath(key), &s));
  const std::optional<E> e = parse(s);
  if (!e) return FieldError(r.FieldPath(key), "expected " + OneOf(values, name) + ", got '" + s + "'");
  *out = *e;
  return Status::Ok();
}

// One field of BuildParams as JSON (the writer and the schema's defaults).
template <class T>
Json FieldJson(const T& value) {
  if constexpr (std::is_same_v<T, std::optional<double>>) {
    return value ? Json(*value) : Json("auto");
  } else if constexpr (std::is_same_v<T, graph::BuildMode>) {
    return graph::BuildModeName(value);
  } else if constexpr (std::is_same_v<T, core::UpAxis>) {
    return core::UpAxisName(value);
  } else {
    return value;
  }
}

template <class E, size_t N>
Json EnumNames(const E (&values)[N], const char* (*name)(E)) {
  Json out = Json::array();
  for (E e : values) out.push_back(name(e));
  return out;
}

}  // namespace

Result<graph::BuildParams> BuildParamsFromJson(const Json& value, std::string_view path,
                                               const graph::BuildParams& defaults) {
  graph::BuildParams p = defaults;
  auto reader_or = ObjectReader::Make(value, std::string(path));
  if (!reader_or.ok()) return reader_or.error();
  ObjectReader& r = reader_or.value();
  Status status = Status::Ok();
  graph::VisitBuildParams(p, [&](const char* key, auto& field, const char*) {
    if (!status.ok()) return;
    using T = std::decay_t<decltype(field)>;
    if constexpr (std::is_same_v<T, double>) {
      status = r.Number(key, &field);
    } else if constexpr (std::is_same_v<T, bool>) {
      status = r.Bool(key, &field);
    } else if constexpr (std::is_same_v<T, int>) {
      status = r.Int(key, -2147483647, 2147483647, &field);  // ranges: graph::ValidateBuildParams
    } else if constexpr (std::is_same_v<T, std::optional<double>>) {
      const Json* t = r.Find(key);
      if (!t) return;
      if (t->is_null() || (t->is_string() && t->get_ref<const std::string&>() == "auto")) {
        field.reset();
      } else if (t->is_number()) {
        double v = 0;
        status = ReadNumber(*t, r.FieldPath(key), &v);
        field = v;
      } else {
        status = TypeError(r.FieldPath(key), "number or \"auto\"", *t);
      }
    } else if constexpr (std::is_same_v<T, graph::BuildMode>) {
      status = ReadEnum(r, key, graph::kBuildModes, ModeName, graph::ParseBuildMode, &field);
    } else {
      static_assert(std::is_same_v<T, core::UpAxis>);
      status = ReadEnum(r, key, kUpAxes, UpName, ParseUp, &field);
    }
  });
  MG_RETURN_IF_ERROR(status);
  MG_RETURN_IF_ERROR(r.Finish());
  MG_RETURN_IF_ERROR(graph::ValidateBuildParams(p));
  return p;
}

Json BuildParamsToJson(const graph::BuildParams& p) {
  Json j = Json::object();
  graph::VisitBuildParams(p, [&j](const char* key, const auto& field, const char*) { j[key] = FieldJson(field); });
  return j;
}

Json BuildParamsSchema() {
  Json properties = Json::object();
  const graph::BuildParams defaults;
  graph::VisitBuildParams(defaults, [&properties](const char* key, const auto& field, const char* description) {
    using T = std::decay_t<decltype(field)>;
    Json p;
    if constexpr (std::is_same_v<T, double>) {
      p = {{"type", "number"}};
    } else if constexpr (std::is_same_v<T, bool>) {
      p = {{"type", "boolean"}};
    } else if constexpr (std::is_same_v<T, int>) {
      p = {{"type", "integer"}};
    } else if constexpr (std::is_same_v<T, std::optional<double>>) {
      p = {{"oneOf", Json::array({{{"type", "number"}}, {{"type", "string"}, {"enum", {"auto"}}}})},
           {"nullable", true}};
    } else if constexpr (std::is_same_v<T, graph::BuildMode>) {
      p = {{"type", "string"}, {"enum", EnumNames(graph::kBuildModes, ModeName)}};
    } else {
      p = {{"type", "string"}, {"enum", EnumNames(kUpAxes, UpName)}};
    }
    p["default"] = FieldJson(field);
    p["description"] = description;
    properties[key] = std::move(p);
  });
  return {{"type", "object"},
          {"additionalProperties", false},
          {"description", "how the graph is built (every field optional; the graph file stores the same fields)"},
          {"properties", std::move(properties)}};
}

}  // namespace mg::api
