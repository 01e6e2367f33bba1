#include "graph/feature_database.h"

#include <algorithm>
#include <cmath>

#include "core/foot_contact.h"
#include "core/format.h"
#include "core/kinematics.h"
#include "core/rotation.h"

namespace mg::graph {
namespace {

constexpr FeatureGroupInfo kGroups[kNumFeatureGroups] = {
    {"foot_position", 0, 6},
    {"foot_velocity", 6, 6},
    {"travel_velocity", 12, 3},
    {"trajectory_position", 15, 6},
    {"trajectory_facing", 21, 6},
};
static_assert(21 + 6 == kFeatureDims);

// Central difference of a per-frame 3-vector sequence (one-sided at the ends), per second.
Eigen::Vector3d Velocity(const std::vector<Eigen::Vector3d>& pos, int J, int j, int f, int n, double dt) {
  const int a = std::max(0, f - 1), b = std::min(n - 1, f + 1);
  if (a == b) return Eigen::Vector3d::Zero();
  return (pos[static_cast<size_t>(b) * J + j] - pos[static_cast<size_t>(a) * J + j]) / ((b - a) * dt);
}

}  // namespace

const FeatureGroupInfo& GroupInfo(int group) { return kGroups[group]; }

int GroupOfDim(int d) {
  for (int g = kNumFeatureGroups - 1; g >= 0; --g)
    if (d >= kGroups[g].begin) return g;
  return 0;
}

Status ValidateWeights(const FeatureWeights& weights, const std::string& field) {
  bool any = false;
  for (int g = 0; g < kNumFeatureGroups; ++g) {
    const double w = weights.w[g];
    if (!std::isfinite(w) || w < 0 || w > 1e6)
      return MakeError(ErrorCode::kInvalidArgument, field + "." + kGroups[g].name +
                                                        ": expected a finite value in [0, 1e6], got " + core::General(w));
    any = any || w > 0;
  }
  if (!any) return MakeError(ErrorCode::kInvalidArgument, field + ": at least one weight must be > 0");
  return Status::Ok();
}

int FeatureDatabase::num_candidates() const {
  return static_cast<int>(std::count(candidate.begin(), candidate.end(), uint8_t{1}));
}

void FeatureDatabase::Normalize(const float* raw_row, float* out) const {
  for (int d = 0; d < kFeatureDims; ++d) out[d] = (raw_row[d] - mean[d]) / scale[GroupOfDim(d)];
}

Result<FeatureDatabase> BuildFeatureDatabase(const MotionDatabase& db) {
  if (!db.skeleton || db.clips.empty() || static_cast<int>(db.floor.size()) != db.num_clips())
    return MakeError(ErrorCode::kFailedPrecondition, "features: the motion database is not finalized");
  auto feet = core::DetectFootJoints(*db.skeleton);
  if (!feet.ok())
    return MakeError(ErrorCode::kFailedPrecondition, "features: motion matching needs two feet: " + feet.error().message);
  FeatureDatabase fd;
  fd.num_frames = db.num_frames();
  fd.frame_time = db.frame_time;
  for (int k = 0; k < kTrajectorySamples; ++k)
    fd.future_frames[k] = std::max(k + 1, static_cast<int>(std::lround((k + 1) / 3.0 / db.frame_time)));
  fd.feet = {feet->feet[0].ankle(), feet->feet[1].ankle()};
  fd.raw.assign(static_cast<size_t>(fd.num_frames) * kFeatureDims, 0.f);
  fd.candidate.assign(fd.num_frames, 0);

  const int J = db.skeleton->num_joints();
  const int travel = db.travel.joint >= 0 && db.travel.joint < J ? db.travel.joint : 0;
  const double dt = db.frame_time;
  const int F1 = fd.future_frames[0], F3 = fd.future_frames[kTrajectorySamples - 1];
  for (int c = 0; c < db.num_clips(); ++c) {
    const core::Motion& m = db.clips[c];
    const core::FloorTrajectory& fl = db.floor[c];
    const int n = m.num_frames();
    const std::vector<Eigen::Vector3d> pos = core::GlobalPositions(m);
    for (int f = 0; f < n; ++f) {
      const int g = db.clip_offset[c] + f;
      float* row = fd.raw.data() + static_cast<size_t>(g) * kFeatureDims;
      const double h = fl.heading[f];
      const Eigen::Quaterniond to_local = core::YawRotation(-h);
      const Eigen::Vector3d origin(fl.position[f].x(), 0, fl.position[f].y());
      auto put3 = [&](int at, const Eigen::Vector3d& v) {
        for (int a = 0; a < 3; ++a) row[at + a] = static_cast<float>(v[a]);
      };
      for (int s = 0; s < 2; ++s) {
        const int j = fd.feet[s];
        put3(kGroups[kFootPosition].begin + 3 * s, to_local * (pos[static_cast<size_t>(f) * J + j] - origin));
        put3(kGroups[kFootVelocity].begin + 3 * s, to_local * Velocity(pos, J, j, f, n, dt));
      }
      put3(kGroups[kTravelVelocity].begin, to_local * Velocity(pos, J, travel, f, n, dt));
      for (int k = 0; k < kTrajectorySamples; ++k) {
        const int ff = std::min(n - 1, f + fd.future_frames[k]);
        const Eigen::Vector2d d = fl.position[ff] - fl.position[f];
        const Eigen::Vector3d l = to_local * Eigen::Vector3d(d.x(), 0, d.y());
        row[kGroups[kTrajectoryPosition].begin + 2 * k] = static_cast<float>(l.x());
        row[kGroups[kTrajectoryPosition].begin + 2 * k + 1] = static_cast<float>(l.z());
        const double dh = fl.heading[ff] - h;
        row[kGroups[kTrajectoryFacing].begin + 2 * k] = static_cast<float>(std::sin(dh));
        row[kGroups[kTrajectoryFacing].begin + 2 * k + 1] = static_cast<float>(std::cos(dh));
      }
      fd.candidate[g] = f >= 1 && f + F3 <= n - 1 - F1;
    }
  }
  const int nc = fd.num_candidates();
  if (nc == 0)
    return MakeError(ErrorCode::kFailedPrecondition,
                     "features: no clip is long enough for motion matching (each needs more than " +
                         core::General((F3 + F1 + 1) * dt) + " s)");
  // Normalisation over the candidates (double sums).
  std::array<double, kFeatureDims> sum{}, sum2{};
  for (int g = 0; g < fd.num_frames; ++g) {
    if (!fd.candidate[g]) continue;
    const float* r = fd.row(g);
    for (int d = 0; d < kFeatureDims; ++d) sum[d] += r[d];
  }
  for (int d = 0; d < kFeatureDims; ++d) fd.mean[d] = static_cast<float>(sum[d] / nc);
  for (int g = 0; g < fd.num_frames; ++g) {
    if (!fd.candidate[g]) continue;
    const float* r = fd.row(g);
    for (int d = 0; d < kFeatureDims; ++d) sum2[d] += (r[d] - fd.mean[d]) * double(r[d] - fd.mean[d]);
  }
  for (int gr = 0; gr < kNumFeatureGroups; ++gr) {
    double s = 0;
    for (int d = kGroups[gr].begin; d < kGroups[gr].begin + kGroups[gr].size; ++d) s += std::sqrt(sum2[d] / nc);
    s /= kGroups[gr].size;
    fd.scale[gr] = s > 1e-9 ? static_cast<float>(s) : 1.f;
  }
  // What is built passes the graph file reader's own check: clips whose coordinates
  // or frame time drive a feature past 1e12 or to infinity (a graph file read with
  // extreme but finite values) cannot be matched, rather than give features that no
  // reader takes back (fuzz/graph_file_fuzz.cc found it; fuzz/corpus_graph_file/).
  if (Status ok = CheckFeatureDatabase(fd, db); !ok.ok())
    return MakeError(ErrorCode::kFailedPrecondition,
                     ok.error().message + " (the clips are out of range for motion matching)");
  return fd;
}

Status CheckFeatureDatabase(const FeatureDatabase& fd, const MotionDatabase& db) {
  auto bad = [](const std::string& m) { return MakeError(ErrorCode::kCorrupt, "features: " + m); };
  if (fd.num_frames != db.num_frames())
    return bad(std::to_string(fd.num_frames) + " frames, the clips have " + std::to_string(db.num_frames()));
  if (fd.raw.size() != static_cast<size_t>(fd.num_frames) * kFeatureDims || fd.candidate.size() != static_cast<size_t>(fd.num_frames))
    return bad("row count does not match the frame count");
  if (std::abs(fd.frame_time - db.frame_time) > 1e-9 * std::max(1.0, db.frame_time))
    return bad("frame time " + core::General(fd.frame_time) + " s, the clips have " + core::General(db.frame_time) + " s");
  const int J = db.skeleton ? db.skeleton->num_joints() : 0;
  for (int s = 0; s < 2; ++s)
    if (fd.feet[s] < 0 || fd.feet[s] >= J) return bad("foot joint " + std::to_string(fd.feet[s]) + " outside the skeleton");
  int prev = 0;
  for (int k = 0; k < kTrajectorySamples; ++k) {
    if (fd.future_frames[k] <= prev || fd.future_frames[k] > 100000)
      return bad("future frame offsets must increase from 1 (got " + std::to_string(fd.future_frames[k]) + ")");
    prev = fd.future_frames[k];
  }
  for (float v : fd.raw)
    if (!(std::abs(v) <= 1e12f)) return bad("a feature value is not finite or beyond 1e12");
  for (int d = 0; d < kFeatureDims; ++d)
    if (!(std::abs(fd.mean[d]) <= 1e12f)) return bad("mean " + std::to_string(d) + " not finite");
  for (int g = 0; g < kNumFeatureGroups; ++g)
    if (!(fd.scale[g] > 0 && fd.scale[g] <= 1e12f)) return bad(std::string("scale of ") + kGroups[g].name + " not in (0, 1e12]");
  if (Status s = ValidateWeights(fd.default_weights, "default weights"); !s.ok()) return bad(s.error().message);
  // Candidates must have their future inside their clip.
  const int F1 = fd.future_frames[0], F3 = fd.future_frames[kTrajectorySamples - 1];
  int count = 0;
  for (int c = 0; c < db.num_clips(); ++c) {
    const int n = db.clips[c].num_frames();
    for (int f = 0; f < n; ++f) {
      const uint8_t v = fd.candidate[db.clip_offset[c] + f];
      if (v > 1) return bad("candidate flag not 0 or 1");
      if (v && !(f >= 1 && f + F3 <= n - 1 - F1))
        return bad("frame " + std::to_string(f) + " of clip " + std::to_string(c) + " is a candidate without enough future");
      count += v;
    }
  }
  if (count == 0) return bad("no candidate frames");
  return Status::Ok();
}

}  // namespace mg::graph
