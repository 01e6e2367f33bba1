// Test / benchmark helper: small working-rate MotionDatabases from real BVH files.
// Header-only so the benchmarks can use it too. Not part of the library: the real
// pipeline is graph_builder.h.
#pragma once

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/bvh_reader.h"
#include "core/foot_contact.h"
#include "core/hygiene.h"
#include "core/time_warp.h"
#include "graph/motion_database.h"

namespace mg::test {

struct LoadOptions {
  double fps = 30;                  // working rate
  bool drop_first_frame = false;    // cmu/: frame 0 is the converter's T-pose
  int min_frames = 21;              // working-rate frames; shorter clean pieces are dropped
  int max_frames_per_clip = 0;      // 0 = all
};

// The same clip on another skeleton with the same joints and channel layout
// (copies local rotations and translation slots). CMU subjects differ in bone
// lengths; a database needs one skeleton, so the test data use the first clip's.
inline Result<core::Motion> Rebase(const core::Motion& m, const core::SkeletonPtr& skeleton) {
  const core::Skeleton& a = m.skeleton();
  const core::Skeleton& b = *skeleton;
  if (a.num_joints() != b.num_joints() || a.translated_joints() != b.translated_joints())
    return MakeError(ErrorCode::kInvalidArgument, "rebase: " + m.name() + ": different joints");
  for (int j = 0; j < a.num_joints(); ++j)
    if (a.joint(j).name != b.joint(j).name || a.parent(j) != b.parent(j))
      return MakeError(ErrorCode::kInvalidArgument, "rebase: " + m.name() + ": different joints");
  core::Motion out(skeleton, m.frame_time(), m.num_frames());
  for (int f = 0; f < m.num_frames(); ++f) {
    for (int j = 0; j < m.num_joints(); ++j) out.rotation(f, j) = m.rotation(f, j);
    for (int s = 0; s < m.num_slots(); ++s) out.translation(f, s) = m.translation(f, s);
  }
  out.set_name(m.name());
  return out;
}

// Reads, cleans (core hygiene; frame 0 dropped first if asked), resamples to the
// working rate. Appends the clean pieces to `out`.
inline Status LoadWorkingClips(const std::filesystem::path& file, const LoadOptions& opt,
                               std::vector<core::Motion>* out) {
  auto read = core::ReadBvhFile(file);
  if (!read.ok()) return read.error();
  core::Motion m = std::move(read.value());
  const std::string name = m.name();
  if (opt.drop_first_frame) {
    m = m.Slice(1, m.num_frames());
    m.set_name(name);
  }
  const int min_source = static_cast<int>(std::ceil(opt.min_frames * m.fps() / opt.fps));
  for (core::Motion& piece : core::CleanClip(m, core::AnalyzeClip(m), min_source)) {
    auto r = core::Resample(piece, opt.fps);
    if (!r.ok()) return r.error();
    core::Motion w = std::move(r.value());
    if (opt.max_frames_per_clip > 0 && w.num_frames() > opt.max_frames_per_clip) {
      const std::string n = w.name();
      w = w.Slice(0, opt.max_frames_per_clip);
      w.set_name(n);
    }
    if (w.num_frames() >= opt.min_frames) out->push_back(std::move(w));
  }
  return Status::Ok();
}

// Database of the given clips on the first clip's skeleton, finalized.
inline Result<graph::MotionDatabase> MakeDatabase(std::vector<core::Motion> clips) {
  if (clips.empty()) return MakeError(ErrorCode::kInvalidArgument, "no clips");
  graph::MotionDatabase db;
  db.skeleton = clips[0].skeleton_ptr();
  db.frame_time = clips[0].frame_time();
  for (core::Motion& c : clips) {
    if (c.skeleton_ptr() != db.skeleton) {
      auto r = Rebase(c, db.skeleton);
      if (!r.ok()) continue;
      c = std::move(r.value());
    }
    graph::ClipSource src;
    src.name = c.name();
    db.sources.push_back(src);
    db.clips.push_back(std::move(c));
  }
  Status st = db.Finalize();
  if (!st.ok()) return st.error();
  return db;
}

inline Result<graph::MotionDatabase> LoadDatabase(const std::vector<std::filesystem::path>& files,
                                                  const LoadOptions& opt) {
  std::vector<core::Motion> clips;
  for (const auto& f : files) {
    Status st = LoadWorkingClips(f, opt, &clips);
    if (!st.ok()) return st.error();
  }
  return MakeDatabase(std::move(clips));
}

// Per global frame: bit f = foot f in contact (core foot-contact detection).
inline Result<std::vector<uint8_t>> ContactMask(const graph::MotionDatabase& db) {
  auto feet = core::DetectFootJoints(*db.skeleton);
  if (!feet.ok()) return feet.error();
  std::vector<uint8_t> mask;
  mask.reserve(db.num_frames());
  for (const core::Motion& m : db.clips) {
    auto c = core::DetectContacts(m, feet.value());
    if (!c.ok()) return c.error();
    for (int f = 0; f < m.num_frames(); ++f)
      mask.push_back(static_cast<uint8_t>((c->contact[0][f] ? 1 : 0) | (c->contact[1][f] ? 2 : 0)));
  }
  return mask;
}

}  // namespace mg::test
