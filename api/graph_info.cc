#include "api/graph_info.h"

#include "api/build_params_json.h"
#include "api/names.h"
#include "api/report_json.h"
#include "graph/relative_threshold.h"

namespace mg::api {

const char* GraphStatusName(GraphStatus status) {
  switch (status) {
    case GraphStatus::kBuilding: return "building";
    case GraphStatus::kReady: return "ready";
    case GraphStatus::kFailed: return "failed";
  }
  return "failed";
}

std::optional<GraphStatus> ParseGraphStatus(std::string_view name) {
  if (name == "building") return GraphStatus::kBuilding;
  if (name == "ready") return GraphStatus::kReady;
  if (name == "failed") return GraphStatus::kFailed;
  return std::nullopt;
}

Json GraphInfoToJson(const GraphInfo& info) {
  Json j;
  j["id"] = info.id;
  j["name"] = info.name;
  j["status"] = GraphStatusName(info.status);
  j["progress"] = info.progress;
  if (!info.stage.empty()) j["stage"] = info.stage;
  if (!info.error.empty()) j["error"] = info.error;
  j["clips"] = info.clips;
  j["origin"] = info.origin;
  j["params"] = BuildParamsToJson(info.params);
  j["stats"] = info.report ? BuildReportToJson(*info.report) : Json::object();
  j["created_at"] = info.created_at;
  if (!info.finished_at.empty()) j["finished_at"] = info.finished_at;
  return j;
}

Json GraphSummaryToJson(const GraphInfo& info) {
  Json j = GraphInfoToJson(info);
  j.erase("params");
  const size_t clips = info.clips.size();
  j.erase("clips");
  j["num_clips"] = clips;
  Json& stats = j["stats"];
  // The per-clip and per-stage lists are what make a record large (a cmu/ graph:
  // ~18 KB, mostly hygiene findings); their counts stay.
  if (info.report) {
    stats.erase("hygiene_findings");
    stats.erase("rejected_clips");
    stats.erase("stages");
    stats["hygiene_findings_count"] = info.report->hygiene_findings.size();
    stats["rejected_clips_count"] = info.report->rejected_clips.size();
  }
  return j;
}

Result<GraphInfo> GraphInfoFromJson(const Json& value, std::string_view what) {
  GraphInfo info;
  auto r_or = ObjectReader::Make(value, std::string(what));
  if (!r_or.ok()) return r_or.error();
  ObjectReader& r = r_or.value();
  MG_RETURN_IF_ERROR(ReadStoredId(r, "graph", &info.id));
  MG_RETURN_IF_ERROR(r.String("name", &info.name));
  std::string status;
  MG_RETURN_IF_ERROR(r.String("status", &status));
  const auto parsed = ParseGraphStatus(status);
  if (!parsed) return FieldError(r.FieldPath("status"), "expected building, ready or failed, got '" + Printable(status) + "'");
  info.status = *parsed;
  MG_RETURN_IF_ERROR(r.Number("progress", &info.progress));
  MG_RETURN_IF_ERROR(r.String("stage", &info.stage));
  MG_RETURN_IF_ERROR(r.String("error", &info.error));
  if (const Json* clips = r.Find("clips")) {
    if (!clips->is_array()) return TypeError(r.FieldPath("clips"), "array", *clips);
    for (size_t i = 0; i < clips->size(); ++i) {
      std::string c;
      MG_RETURN_IF_ERROR(ReadString((*clips)[i], IndexPath(r.FieldPath("clips"), i), &c));
      info.clips.push_back(std::move(c));
    }
  }
  MG_RETURN_IF_ERROR(r.String("origin", &info.origin));
  if (const Json* params = r.Find("params")) {
    auto p = BuildParamsFromJson(*params, "params");
    if (!p.ok()) return FieldError(what, p.error().message);
    info.params = p.value();
  }
  r.Find("stats");
  MG_RETURN_IF_ERROR(r.String("created_at", &info.created_at));
  MG_RETURN_IF_ERROR(r.String("finished_at", &info.finished_at));
  MG_RETURN_IF_ERROR(r.Finish());
  return info;
}

Result<GraphCreateRequest> ParseGraphCreateRequest(std::string_view body, const Limits& limits,
                                                   const graph::BuildParams& defaults) {
  GraphCreateRequest req;
  req.params = defaults;
  bool blank = true;
  for (char c : body) blank = blank && (c == ' ' || c == '\t' || c == '\r' || c == '\n');
  if (blank) return req;
  auto json = ParseJson(body, "body", JsonShapeLimits{limits.json_max_depth, limits.json_max_elements});
  if (!json.ok()) return json.error();
  auto r_or = ObjectReader::Make(json.value(), "");
  if (!r_or.ok()) return r_or.error();
  ObjectReader& r = r_or.value();
  if (const Json* name = r.Find("name")) {
    std::string n;
    MG_RETURN_IF_ERROR(ReadString(*name, "name", &n));
    MG_RETURN_IF_ERROR(ValidateNewName(n, "name"));
    req.name = n;
  }
  if (const Json* clips = r.Find("clips")) {
    if (!clips->is_array()) return TypeError("clips", "array of clip ids or names", *clips);
    if (clips->empty()) return FieldError("clips", "expected at least 1 clip, got 0 (omit the field to use every clip)");
    if (clips->size() > static_cast<size_t>(limits.max_build_clips))
      return FieldError("clips", "expected at most " + std::to_string(limits.max_build_clips) +
                                     " clips (--max-build-clips), got " + std::to_string(clips->size()));
    std::vector<std::string> list;
    for (size_t i = 0; i < clips->size(); ++i) {
      std::string c;
      MG_RETURN_IF_ERROR(ReadString((*clips)[i], IndexPath("clips", i), &c));
      if (!IsValidId(c)) MG_RETURN_IF_ERROR(ValidateName(c, IndexPath("clips", i)));
      for (size_t k = 0; k < list.size(); ++k)
        if (list[k] == c)
          return FieldError(IndexPath("clips", i), "clip '" + Printable(c) + "' is listed twice (also clips[" +
                                                       std::to_string(k) + "])");
      list.push_back(std::move(c));
    }
    req.clips = std::move(list);
  }
  if (const Json* params = r.Find("params")) {
    auto p = BuildParamsFromJson(*params, "params", defaults);
    if (!p.ok()) return p.error();
    req.params = p.value();
    if (req.params.threshold)  // before queueing; stored metadata is read without it
      MG_RETURN_IF_ERROR(graph::CheckRelativeThreshold(*req.params.threshold, "params.threshold"));
    if (req.params.image_size > limits.max_image_size)
      return FieldError("params.image_size", "expected at most " + std::to_string(limits.max_image_size) +
                                                 " (--max-image-size), got " + std::to_string(req.params.image_size));
    if (req.params.dense_limit_frames > limits.max_dense_limit_frames)
      return FieldError("params.dense_limit_frames",
                        "expected at most " + std::to_string(limits.max_dense_limit_frames) +
                            " (--max-dense-limit-frames), got " + std::to_string(req.params.dense_limit_frames));
  }
  MG_RETURN_IF_ERROR(r.Finish());
  return req;
}

}  // namespace mg::api
