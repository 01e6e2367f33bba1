#include "api/names.h"

namespace mg::api {

bool IsValidId(std::string_view id) {
  if (id.size() != kIdLength) return false;
  for (char c : id)
    if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9'))) return false;
  return true;
}

Status ValidateName(std::string_view name, std::string_view field) {
  bool ok = !name.empty() && name.size() <= kMaxNameLength && name[0] != '.';
  for (char c : name)
    ok = ok && ((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' || c == '_' ||
                c == '-');
  if (ok) return Status::Ok();
  return MakeError(ErrorCode::kInvalidArgument,
                   std::string(field) + ": expected 1.." + std::to_string(kMaxNameLength) +
                       " characters of [A-Za-z0-9._-] (not starting with '.'), got '" + Printable(name) + "'");
}

Status ValidateNewName(std::string_view name, std::string_view field) {
  MG_RETURN_IF_ERROR(ValidateName(name, field));
  if (IsValidId(name))
    return MakeError(ErrorCode::kInvalidArgument,
                     std::string(field) + ": '" + std::string(name) + "' has the form of an id ([a-z0-9]{" +
                         std::to_string(kIdLength) + "}), which could name another object; pick another name");
  return Status::Ok();
}

Status ReadStoredId(ObjectReader& r, std::string_view kind, std::string* id) {
  const Json* value = r.Find("id");
  if (!value) return FieldError(r.FieldPath("id"), "required");
  MG_RETURN_IF_ERROR(ReadString(*value, r.FieldPath("id"), id));
  if (!IsValidId(*id))
    return FieldError(r.FieldPath("id"), "not a " + std::string(kind) + " id: '" + Printable(*id) + "'");
  return Status::Ok();
}

std::string Printable(std::string_view text) {
  std::string out;
  for (char c : text.substr(0, 64)) {
    const auto u = static_cast<unsigned char>(c);
    out += (u < 0x20 || u >= 0x7f) ? '?' : c;
  }
  if (text.size() > 64) out += "...";
  return out;
}

}  // namespace mg::api
