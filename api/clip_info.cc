#include "api/clip_info.h"

#include "api/names.h"
#include "core/format.h"

namespace mg::api {

void DescribeMotion(const core::Motion& motion, const core::HygieneReport& hygiene, ClipInfo* info) {
  info->frames = motion.num_frames();
  info->fps = motion.fps();
  info->joints = motion.num_joints();
  info->duration_s = motion.duration();
  info->hygiene.clear();
  for (const auto& f : hygiene.findings)
    info->hygiene.push_back({core::HygieneKindName(f.kind), f.first_frame, f.last_frame, f.description});
}

Json ClipInfoToJson(const ClipInfo& info) {
  Json j;
  j["id"] = info.id;
  j["name"] = info.name;
  j["frames"] = info.frames;
  j["fps"] = info.fps;
  j["joints"] = info.joints;
  j["duration_s"] = info.duration_s;
  Json hygiene = Json::array();
  for (const auto& h : info.hygiene)
    hygiene.push_back({{"kind", h.kind},
                       {"first_frame", h.first_frame},
                       {"last_frame", h.last_frame},
                       {"description", h.description}});
  j["hygiene"] = std::move(hygiene);
  j["checksum"] = core::Hex64(info.checksum);
  j["bytes"] = info.bytes;
  j["created_at"] = info.created_at;
  return j;
}

Result<ClipInfo> ClipInfoFromJson(const Json& value, std::string_view what) {
  ClipInfo info;
  auto r_or = ObjectReader::Make(value, std::string(what));
  if (!r_or.ok()) return r_or.error();
  ObjectReader& r = r_or.value();
  MG_RETURN_IF_ERROR(ReadStoredId(r, "clip", &info.id));
  MG_RETURN_IF_ERROR(r.String("name", &info.name));
  MG_RETURN_IF_ERROR(ValidateName(info.name, r.FieldPath("name")));
  MG_RETURN_IF_ERROR(r.Int("frames", 0, 2147483647, &info.frames));
  MG_RETURN_IF_ERROR(r.Number("fps", &info.fps));
  MG_RETURN_IF_ERROR(r.Int("joints", 0, 2147483647, &info.joints));
  MG_RETURN_IF_ERROR(r.Number("duration_s", &info.duration_s));
  if (const Json* hygiene = r.Find("hygiene")) {
    if (!hygiene->is_array()) return TypeError(r.FieldPath("hygiene"), "array", *hygiene);
    for (size_t i = 0; i < hygiene->size(); ++i) {
      auto h_or = ObjectReader::Make((*hygiene)[i], IndexPath(r.FieldPath("hygiene"), i));
      if (!h_or.ok()) return h_or.error();
      ObjectReader& h = h_or.value();
      HygieneItem item;
      MG_RETURN_IF_ERROR(h.String("kind", &item.kind));
      MG_RETURN_IF_ERROR(h.Int("first_frame", 0, 2147483647, &item.first_frame));
      MG_RETURN_IF_ERROR(h.Int("last_frame", 0, 2147483647, &item.last_frame));
      MG_RETURN_IF_ERROR(h.String("description", &item.description));
      MG_RETURN_IF_ERROR(h.Finish());
      info.hygiene.push_back(std::move(item));
    }
  }
  std::string hex;
  MG_RETURN_IF_ERROR(r.String("checksum", &hex));
  if (!hex.empty()) {
    if (hex.size() > 16 || hex.find_first_not_of("0123456789abcdef") != std::string::npos)
      return FieldError(r.FieldPath("checksum"), "expected 16 hex digits, got '" + Printable(hex) + "'");
    info.checksum = std::stoull(hex, nullptr, 16);
  }
  MG_RETURN_IF_ERROR(r.Uint64("bytes", &info.bytes));
  MG_RETURN_IF_ERROR(r.String("created_at", &info.created_at));
  MG_RETURN_IF_ERROR(r.Finish());
  return info;
}

}  // namespace mg::api
