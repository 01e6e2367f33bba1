// The interactive motion-matching session routes (session_store.h; contract in
// api/openapi.cc and docs/api.md):
//   POST   /v1/graphs/{id}/sessions              {"start": {"clip", "frame"}, "position": [x, z],
//                                                 "heading_rad": h, "matching": {...}}  -> 201
//   POST   /v1/graphs/{id}/sessions/{sid}/step   {"velocity": [vx, vz], "facing_rad": h,
//                                                 "trajectory": [[x, z, heading] x 3], "frames": n}
//   DELETE /v1/graphs/{id}/sessions/{sid}        -> 200 {"deleted": true}
// Frames come back as the graph skeleton's local joint rotations (quaternions
// [w, x, y, z], in the skeleton's joint order, listed with their parents by the
// create response) and translation slots ([x, y, z], file units), the world joint
// positions, the root transform (joint 0's world position and orientation) and
// the travel joint's floor position and heading.
#include <cmath>

#include "api/json_fields.h"
#include "api/session_request_json.h"
#include "api/synthesize_request_json.h"
#include "core/kinematics.h"
#include "core/rotation.h"
#include "server/service.h"

namespace mg::server {
namespace {

using api::Json;

Json Vec(const Eigen::Vector3d& v) { return Json::array({v.x(), v.y(), v.z()}); }
Json Quat(const Eigen::Quaterniond& q) { return Json::array({q.w(), q.x(), q.y(), q.z()}); }

Json FrameJson(const graph::MotionDatabase& db, const StepFrame& f) {
  const core::Skeleton& sk = *db.skeleton;
  Json rot = Json::array(), tr = Json::array();
  for (const auto& q : f.pose.rotations) rot.push_back(Quat(q));
  for (const auto& t : f.pose.translations) tr.push_back(Vec(t));
  const int slot = sk.translation_slot(0);
  const Eigen::Vector3d root = slot >= 0 ? f.pose.translations[slot] : sk.joint(0).offset;
  // World joint positions (forward kinematics), for drawing.
  const core::GlobalPose world = core::ForwardKinematics(sk, f.pose);
  Json pos = Json::array();
  for (const auto& p : world.positions) pos.push_back(Vec(p));
  return Json{{"rotations", std::move(rot)},
              {"translations", std::move(tr)},
              {"positions", std::move(pos)},
              {"root", {{"position", Vec(root)}, {"rotation", Quat(f.pose.rotations[0])}}},
              {"floor", {{"position", Json::array({f.position.x(), f.position.y()})}, {"heading_rad", f.heading}}},
              {"clip", db.sources[f.clip].name},
              {"frame", f.frame}};
}

Json StepJson(const graph::MotionDatabase& db, const StepResult& r) {
  Json frames = Json::array();
  for (const StepFrame& f : r.frames) frames.push_back(FrameJson(db, f));
  return Json{{"frames", std::move(frames)}, {"switches", r.switches}, {"frame_time_s", r.frame_time}};
}

HttpResponse BadRequest(const Status& s) { return ErrorResponse(api::ToApiError(s.error())); }

// The body under the server's JSON limits (--json-max-depth, --json-max-elements); empty = {}.
Result<Json> ParseBody(const HttpRequest& req, const api::Limits& lim) {
  return api::ParseJson(req.body.empty() ? std::string_view("{}") : std::string_view(req.body), "body",
                        api::JsonShapeLimits{lim.json_max_depth, lim.json_max_elements});
}

}  // namespace

HttpResponse Service::CreateSession(const HttpRequest& req) {
  GraphSnapshot g;
  api::ApiError error;
  if (!ReadyGraph(req.params.at(0), &g, &error)) return ErrorResponse(error);
  const graph::MotionGraph& mg = g.serving->graph();
  const graph::MotionDatabase& db = mg.database();
  auto body = ParseBody(req, options_.limits);
  if (!body.ok()) return ErrorResponse(api::ToApiError(body.error()));
  auto call = api::ReadSessionStart(body.value());  // the field lists: api/session_request_json.h
  if (!call.ok()) return ErrorResponse(api::ToApiError(call.error()));
  int clip = mg.node(mg.default_start_node()).clip;
  int frame = mg.node(mg.default_start_node()).frame;
  if (const std::optional<std::string>& name = call->start.clip) {
    clip = db.FindClip(*name);
    if (clip < 0) return ErrorResponse(api::MakeApiError(404, "not_found", "start.clip: unknown clip '" + *name + "'"));
    frame = 0;
  }
  if (call->start.frame) {
    frame = *call->start.frame;
    const int last = db.clips[clip].num_frames() - 1;
    if (frame > last)
      return BadRequest(api::FieldError("start.frame", "expected 0.." + std::to_string(last) + ", got " + std::to_string(frame)));
  }
  const Eigen::Vector2d position = call->position.value_or(db.floor[clip].position[frame]);
  const double heading = call->heading_rad.value_or(db.floor[clip].heading[frame]);
  const core::FloorTransform placement =
      core::AlignFloor(db.floor[clip].position[frame], db.floor[clip].heading[frame], position, heading);
  bool at_limit = false;
  auto id = sessions_.Create(g.info.id, g.serving, clip, frame, placement, call->matching, &at_limit);
  if (!id.ok()) {
    if (at_limit)
      return ErrorResponse(api::MakeApiError(429, "too_many_sessions", id.error().message));
    return ErrorResponse(api::ToApiError(id.error()));
  }
  auto peek = sessions_.Peek(g.info.id, *id);
  if (!peek.ok()) return ErrorResponse(api::ToApiError(peek.error()));
  Json names = Json::array(), parents = Json::array();
  for (const core::Joint& j : db.skeleton->joints()) {
    names.push_back(j.name);
    parents.push_back(j.parent);
  }
  Json out = {{"id", *id},
              {"joints", std::move(names)},
              {"parents", std::move(parents)},
              {"graph", g.info.id},
              {"frame_time_s", db.frame_time},
              {"idle_timeout_s", sessions_.limits().idle_timeout_s},
              {"max_frames_per_step", sessions_.limits().max_frames_per_step},
              {"frame", FrameJson(db, peek->frames[0])}};
  HttpResponse res = JsonResponse(201, out);
  res.headers.emplace_back("Location", "/v1/graphs/" + g.info.id + "/sessions/" + *id);
  return res;
}

HttpResponse Service::StepSession(const HttpRequest& req) {
  GraphSnapshot g;
  api::ApiError error;
  if (!ReadyGraph(req.params.at(0), &g, &error)) return ErrorResponse(error);
  auto parsed = ParseBody(req, options_.limits);
  if (!parsed.ok()) return ErrorResponse(api::ToApiError(parsed.error()));
  auto r_or = api::ObjectReader::Make(parsed.value(), "");
  if (!r_or.ok()) return ErrorResponse(api::ToApiError(r_or.error()));
  api::ObjectReader& r = r_or.value();
  StepInput in;
  if (const Json* v = r.Find("velocity")) {
    double x = 0, z = 0;
    if (Status s = api::ReadPoint2(*v, "velocity", &x, &z); !s.ok()) return BadRequest(s);
    in.velocity = Eigen::Vector2d(x, z);
  }
  if (Status s = r.OptionalNumber("facing_rad", &in.facing_rad); !s.ok()) return BadRequest(s);
  if (const Json* t = r.Find("trajectory")) {
    if (in.velocity || in.facing_rad)
      return ErrorResponse(api::MakeApiError(400, "invalid_argument", "trajectory: give either trajectory or velocity / facing_rad"));
    if (!t->is_array() || t->size() != graph::kTrajectorySamples)
      return ErrorResponse(api::MakeApiError(400, "invalid_argument",
                                             "trajectory: expected 3 points [x, z, heading_rad] at +1/3, +2/3 and +1 s"));
    graph::DesiredTrajectory d;
    for (int k = 0; k < graph::kTrajectorySamples; ++k) {
      const Json& p = (*t)[k];
      const std::string at = "trajectory[" + std::to_string(k) + "]";
      if (!p.is_array() || p.size() != 3)
        return ErrorResponse(api::MakeApiError(400, "invalid_argument", at + ": expected [x, z, heading_rad]"));
      double v[3];
      for (int a = 0; a < 3; ++a)
        if (Status s = api::ReadNumber(p[a], at + "[" + std::to_string(a) + "]", &v[a]); !s.ok()) return BadRequest(s);
      d.position[k] = {v[0], v[1]};
      d.heading[k] = v[2];
    }
    in.trajectory = d;
  }
  if (Status s = r.Int("frames", 1, sessions_.limits().max_frames_per_step, &in.frames); !s.ok()) return BadRequest(s);
  if (Status s = r.Finish(); !s.ok()) return BadRequest(s);
  auto step = sessions_.Step(g.info.id, req.params.at(1), in);
  if (!step.ok()) return ErrorResponse(api::ToApiError(step.error()));
  return JsonResponse(200, StepJson(g.serving->graph().database(), *step));
}

HttpResponse Service::DeleteSession(const HttpRequest& req) {
  GraphSnapshot g;
  api::ApiError error;
  if (!ReadyGraph(req.params.at(0), &g, &error)) return ErrorResponse(error);
  if (!sessions_.Remove(g.info.id, req.params.at(1)))
    return ErrorResponse(api::MakeApiError(404, "not_found", "session '" + req.params.at(1) + "' not found"));
  return JsonResponse(200, {{"id", req.params.at(1)}, {"deleted", true}});
}

}  // namespace mg::server
