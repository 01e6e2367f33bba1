// JSON and OpenAPI schemas written from a field list: any struct with a
// graph::VisitFields overload (build_report.h, synthesis_report_fields.h) becomes an
// object with one key per field; vectors become arrays; numbers, bools and strings
// stay themselves; an enum becomes its FieldText(value) string. The schema of such a struct lists the same keys with their types
// and the list's descriptions, so the JSON and its schema cannot drift apart.
#pragma once

#include <string>
#include <type_traits>
#include <vector>

#include "api/json_fields.h"

namespace mg::api {

template <class T>
concept HasFields = requires(const T& t) { VisitFields(t, [](const char*, const auto&, const char*) {}); };

template <class T>
struct IsVector : std::false_type {};
template <class T, class A>
struct IsVector<std::vector<T, A>> : std::true_type {};

template <class T>
Json FieldsToJson(const T& value) {
  if constexpr (HasFields<T>) {
    Json j = Json::object();
    VisitFields(value, [&j](const char* name, const auto& field, const char*) { j[name] = FieldsToJson(field); });
    return j;
  } else if constexpr (std::is_enum_v<T>) {
    return Json(FieldText(value));  // the enum's own to-text, next to its field list
  } else if constexpr (IsVector<T>::value) {
    Json a = Json::array();
    for (const auto& item : value) a.push_back(FieldsToJson(item));
    return a;
  } else {
    return Json(value);
  }
}

// The OpenAPI schema of T (a struct with fields, a vector, a number, bool or string).
template <class T>
Json FieldsSchema() {
  if constexpr (HasFields<T>) {
    Json properties = Json::object();
    const T example{};
    VisitFields(example, [&properties](const char* name, const auto& field, const char* description) {
      Json p = FieldsSchema<std::decay_t<decltype(field)>>();
      p["description"] = description;
      properties[name] = std::move(p);
    });
    return {{"type", "object"}, {"properties", std::move(properties)}};
  } else if constexpr (IsVector<T>::value) {
    return {{"type", "array"}, {"items", FieldsSchema<typename T::value_type>()}};
  } else if constexpr (std::is_enum_v<T>) {
    return {{"type", "string"}};
  } else if constexpr (std::is_same_v<T, bool>) {
    return {{"type", "boolean"}};
  } else if constexpr (std::is_integral_v<T>) {
    return {{"type", "integer"}};
  } else if constexpr (std::is_floating_point_v<T>) {
    return {{"type", "number"}};
  } else {
    static_assert(std::is_same_v<T, std::string>, "a field type FieldsSchema does not know");
    return {{"type", "string"}};
  }
}


}  // namespace mg::api
