// A JSON object of a request, read and documented from one list of its fields.
//
// Each field is one ObjectField: its key, what it holds (a member of the struct, read
// by the reader of the member's type, or a reader of its own with its schema, for
// arrays, nested objects and text to parse), its lower bound, whether it is required,
// and its description. From that one list:
//  - ReadObject reads the object into the struct. A present field is read by the
//    reader its type implies, the message naming the field's path
//    ("constraints.poses[2].frame: expected integer, got string"); a required one that
//    is absent is refused ("start.clip: required (the clip to start in)"); so is a
//    field not in the list ("start.frmae: unknown field (expected one of clip, ...)",
//    the keys in the list's order).
//  - ObjectSchema writes its OpenAPI schema: one property per field with the type and
//    minimum the reader checks, the struct's default (from T{}) and the description,
//    "required", and "additionalProperties": false.
// Rules between fields are the list's two hooks: `before` (presence rules, sizes;
// before any value is read) and `after` (checks that need several values).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <type_traits>
#include <variant>
#include <vector>

#include "api/json_fields.h"
#include "core/format.h"

namespace mg::api {

// The context of a field set whose readers need none.
struct NoContext {};

// A field read by its own function: an array of objects, a nested object, text to parse.
template <class T, class Ctx>
struct CustomField {
  Json (*schema)();  // its OpenAPI schema (type, items, properties, default)
  // Reads the present value; the message names `path` (or a path below it).
  Status (*read)(const Json& value, const std::string& path, const Ctx& context, T* out);
};

// What a field holds: a member of T, read by its type's reader (number, integer,
// string, [x, z] point; an optional member is set when the field is present), or a
// custom reader.
template <class T, class Ctx>
using FieldValue =
    std::variant<double T::*, std::optional<double> T::*, int T::*, std::optional<int> T::*, std::string T::*,
                 std::optional<std::string> T::*, Eigen::Vector2d T::*, std::optional<Eigen::Vector2d> T::*,
                 CustomField<T, Ctx>>;

template <class T, class Ctx = NoContext>
struct ObjectField {
  const char* key;
  FieldValue<T, Ctx> value;
  const char* description = "";  // the schema's; "" for none (a "$ref" takes no sibling keys in OpenAPI 3.0)
  // Number and integer members: the least value accepted, the schema's "minimum";
  // -inf for none. Integers are read in [minimum, INT_MAX].
  double minimum = -std::numeric_limits<double>::infinity();
  const char* unit = "";  // " s": the unit in the minimum's message ("expected >= 0 s, got -1")
  // Non-null: the field must be given; the message's detail when it is not
  // ("required ([x, z])"). The schema lists the key in "required".
  const char* required = nullptr;
  // The schema states the member's value in T{} as "default" (number and integer
  // members that are neither optional nor required); false where T{}'s value is not
  // what an absent field means.
  bool states_default = true;
};

template <class T, class Ctx = NoContext>
struct ObjectFields {
  std::span<const ObjectField<T, Ctx>> fields;  // in the order they are read
  const char* description = "";                 // the object schema's; "" for none
  // Before any value is read, after the required fields are checked: which fields
  // exclude or need each other, sizes against the limits; null for none.
  Status (*before)(const ObjectReader& r, const Ctx& context) = nullptr;
  // After every present field is read: rules on several values; null for none.
  Status (*after)(const ObjectReader& r, T* out) = nullptr;
};

namespace object_fields_internal {

inline Status ReadValue(const Json& v, const std::string& path, double minimum, const char* unit, double* out) {
  double d = 0;
  MG_RETURN_IF_ERROR(ReadNumber(v, path, &d));
  if (d < minimum)
    return FieldError(path, "expected >= " + core::General(minimum) + unit + ", got " + core::General(d));
  *out = d;
  return Status::Ok();
}
inline Status ReadValue(const Json& v, const std::string& path, double minimum, const char*, int* out) {
  const int least = std::isfinite(minimum) ? static_cast<int>(std::ceil(minimum)) : std::numeric_limits<int>::min();
  return ReadInt(v, path, least, std::numeric_limits<int>::max(), out);
}
inline Status ReadValue(const Json& v, const std::string& path, double, const char*, std::string* out) {
  return ReadString(v, path, out);
}
inline Status ReadValue(const Json& v, const std::string& path, double, const char*, Eigen::Vector2d* out) {
  return ReadPoint2(v, path, &out->x(), &out->y());
}
template <class V>
Status ReadValue(const Json& v, const std::string& path, double minimum, const char* unit, std::optional<V>* out) {
  V value{};
  MG_RETURN_IF_ERROR(ReadValue(v, path, minimum, unit, &value));
  *out = value;
  return Status::Ok();
}

template <class M>
struct MemberOf;
template <class T, class V>
struct MemberOf<V T::*> {
  using type = V;
};
template <class V>
struct Unoptional {
  using type = V;
};
template <class V>
struct Unoptional<std::optional<V>> {
  using type = V;
};

// A minimum as the schema writes it: a whole number as an integer.
inline Json Bound(double v) { return v == std::floor(v) ? Json(static_cast<long long>(v)) : Json(v); }

}  // namespace object_fields_internal

template <class T, class Ctx>
Json FieldSchema(const ObjectField<T, Ctx>& f, const T& defaults) {
  namespace in = object_fields_internal;
  Json p = std::visit(
      [&](const auto& m) -> Json {
        using M = std::decay_t<decltype(m)>;
        if constexpr (std::is_same_v<M, CustomField<T, Ctx>>) {
          return m.schema();
        } else {
          using V = typename in::MemberOf<M>::type;
          using Plain = typename in::Unoptional<V>::type;
          if constexpr (std::is_same_v<Plain, Eigen::Vector2d>) {
            return {{"$ref", "#/components/schemas/Point"}};
          } else if constexpr (std::is_same_v<Plain, std::string>) {
            return {{"type", "string"}};
          } else {
            Json s = {{"type", std::is_same_v<Plain, int> ? "integer" : "number"}};
            if (std::isfinite(f.minimum)) s["minimum"] = in::Bound(f.minimum);
            if constexpr (std::is_same_v<V, Plain>)
              if (f.states_default && !f.required) s["default"] = defaults.*m;
            return s;
          }
        }
      },
      f.value);
  if (*f.description && !p.contains("$ref")) p["description"] = f.description;
  return p;
}

template <class T, class Ctx>
Json ObjectSchema(const ObjectFields<T, Ctx>& set) {
  const T defaults{};
  Json properties = Json::object(), required = Json::array();
  for (const ObjectField<T, Ctx>& f : set.fields) {
    properties[f.key] = FieldSchema(f, defaults);
    if (f.required) required.push_back(f.key);
  }
  Json out = {{"type", "object"}, {"additionalProperties", false}, {"properties", std::move(properties)}};
  if (!required.empty()) out["required"] = std::move(required);
  if (*set.description) out["description"] = set.description;
  return out;
}

// Reads `value` (the object at `path`, "" for the document root) into *out: the
// required fields are checked, then set.before, then every present field in the
// list's order, then set.after, then unknown fields. Absent fields leave *out as it is.
template <class T, class Ctx>
Status ReadObject(const ObjectFields<T, Ctx>& set, const Json& value, const std::string& path, const Ctx& context,
                  T* out) {
  auto r_or = ObjectReader::Make(value, path);
  if (!r_or.ok()) return r_or.error();
  ObjectReader& r = r_or.value();
  for (const ObjectField<T, Ctx>& f : set.fields)
    if (!r.Find(f.key) && f.required) return FieldError(r.FieldPath(f.key), f.required);
  if (set.before) MG_RETURN_IF_ERROR(set.before(r, context));
  for (const ObjectField<T, Ctx>& f : set.fields) {
    const Json* v = r.Peek(f.key);
    if (!v) continue;
    const std::string field_path = r.FieldPath(f.key);
    MG_RETURN_IF_ERROR(std::visit(
        [&](const auto& m) -> Status {
          if constexpr (std::is_same_v<std::decay_t<decltype(m)>, CustomField<T, Ctx>>)
            return m.read(*v, field_path, context, out);
          else
            return object_fields_internal::ReadValue(*v, field_path, f.minimum, f.unit, &(out->*m));
        },
        f.value));
  }
  if (set.after) MG_RETURN_IF_ERROR(set.after(r, out));
  return r.Finish();
}

// An array of objects of one field list, into *out (resized to the array's size);
// item i's messages name "<path>[i]".
template <class Item>
Status ReadObjectArray(const ObjectFields<Item>& set, const Json& value, const std::string& path,
                       std::vector<Item>* out) {
  if (!value.is_array()) return TypeError(path, "array", value);
  out->clear();
  out->resize(value.size());
  for (size_t i = 0; i < value.size(); ++i)
    MG_RETURN_IF_ERROR(ReadObject(set, value[i], IndexPath(path, i), NoContext{}, &(*out)[i]));
  return Status::Ok();
}

template <class Item>
Json ObjectArraySchema(const ObjectFields<Item>& set) {
  return {{"type", "array"}, {"items", ObjectSchema(set)}};
}

}  // namespace mg::api
