#include "api/build_params_json.h"

namespace mg::api {

Result<graph::BuildParams> BuildParamsFromJson(const Json& value, std::string_view path,
                                               const graph::BuildParams& defaults) {
  graph::BuildParams p = defaults;
  auto reader_or = ObjectReader::Make(value, std::string(path));
  if (!reader_or.ok()) return reader_or.error();
  ObjectReader& r = reader_or.value();
  MG_RETURN_IF_ERROR(r.Number("fps", &p.fps));
  MG_RETURN_IF_ERROR(r.Number("window_s", &p.window_s));
  if (const Json* t = r.Find("threshold")) {
    if (t->is_null() || (t->is_string() && t->get_ref<const std::string&>() == "auto")) {
      p.threshold.reset();
    } else if (t->is_number()) {
      double v = 0;
      MG_RETURN_IF_ERROR(ReadNumber(*t, r.FieldPath("threshold"), &v));
      p.threshold = v;
    } else {
      return TypeError(r.FieldPath("threshold"), "number or \"auto\"", *t);
    }
  }
  MG_RETURN_IF_ERROR(r.Bool("contacts", &p.contacts));
  if (const Json* m = r.Find("mode")) {
    std::string name;
    MG_RETURN_IF_ERROR(ReadString(*m, r.FieldPath("mode"), &name));
    const auto mode = graph::ParseBuildMode(name);
    if (!mode) return FieldError(r.FieldPath("mode"), "expected auto, dense or candidates, got '" + name + "'");
    p.mode = *mode;
  }
  MG_RETURN_IF_ERROR(r.Int("dense_limit_frames", -2147483647, 2147483647, &p.dense_limit_frames));
  MG_RETURN_IF_ERROR(r.Int("knn", -2147483647, 2147483647, &p.knn));
  MG_RETURN_IF_ERROR(r.Int("min_clip_frames", -2147483647, 2147483647, &p.min_clip_frames));
  MG_RETURN_IF_ERROR(r.Bool("trim_hygiene", &p.trim_hygiene));
  MG_RETURN_IF_ERROR(r.Int("image_size", -2147483647, 2147483647, &p.image_size));
  if (const Json* u = r.Find("up_axis")) {
    std::string name;
    MG_RETURN_IF_ERROR(ReadString(*u, r.FieldPath("up_axis"), &name));
    const auto up = core::ParseUpAxis(name);
    if (!up) return FieldError(r.FieldPath("up_axis"), "expected auto, y or z, got '" + name + "'");
    p.up_axis = *up;
  }
  MG_RETURN_IF_ERROR(r.Finish());
  MG_RETURN_IF_ERROR(graph::ValidateBuildParams(p));
  return p;
}

Json BuildParamsToJson(const graph::BuildParams& p) {
  Json j;
  j["fps"] = p.fps;
  j["window_s"] = p.window_s;
  if (p.threshold) {
    j["threshold"] = *p.threshold;
  } else {
    j["threshold"] = "auto";
  }
  j["contacts"] = p.contacts;
  j["mode"] = graph::BuildModeName(p.mode);
  j["dense_limit_frames"] = p.dense_limit_frames;
  j["knn"] = p.knn;
  j["min_clip_frames"] = p.min_clip_frames;
  j["trim_hygiene"] = p.trim_hygiene;
  j["image_size"] = p.image_size;
  j["up_axis"] = core::UpAxisName(p.up_axis);
  return j;
}

}  // namespace mg::api
