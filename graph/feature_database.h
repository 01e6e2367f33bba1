// FeatureDatabase: the motion-matching features (Büttner & Clavet 2015; layout as
// in Holden et al. 2020's Motion-Matching code) of every frame of a
// MotionDatabase, built from the same processed clips as the motion graph.
//
// Floor frame of frame f of clip c: origin at the travel joint's floor position
// (MotionDatabase::floor[c].position[f], height 0 = the world floor), rotated by
// the travel heading h = floor[c].heading[f] so that the character faces +Z:
// a world vector v becomes Ry(-h) v (core::YawRotation), local +X being the
// direction of heading h + pi/2. Lengths are file units, times seconds.
//
// Row of frame f (kFeatureDims floats, in group order):
//   foot position      6  both feet's ankle joints (feet[0], feet[1]): world position
//                         p minus the floor origin (x, 0, z), rotated: x y z each
//   foot velocity      6  both ankles' world velocity, rotated, units/s
//   travel velocity    3  the travel joint's world velocity, rotated, units/s
//   trajectory pos     6  floor position at f + F_k minus the floor origin, rotated, (x, z) for k = 1, 2, 3
//   trajectory facing  6  heading at f + F_k relative to h: (sin(h_k - h), cos(h_k - h)) for k = 1, 2, 3
// F_k = round(k / 3 s / frame_time): +1/3, +2/3 and +1 s. Velocities are central
// differences (p[f+1] - p[f-1]) / (2 dt) inside the clip, one-sided at its ends.
// Feet: core::DetectFootJoints' ankles (feet[0] first), so nothing depends on
// joint names; on the canonical clips of issue 10 foot 0 is the left one.
//
// Candidates: frame f of a clip of n frames is a candidate iff f >= 1 and
// f + F_3 <= n - 1 - F_1: the whole future trajectory lies inside the clip and at
// least 1/3 s more is left after it, so a match never plays into a clip end
// before the next search.
//
// Normalisation, per group g over the candidate frames: mean[d] per dimension,
// scale[g] = the mean over the group's dimensions of their standard deviations
// (1 when that is ~0). Normalised feature z[d] = (raw[d] - mean[d]) / scale[g].
// Matching cost = sum_d weight[g(d)]^2 (z[d] - q[d])^2, weights per group
// (FeatureWeights; defaults below, overridable per request).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/result.h"
#include "graph/motion_database.h"

namespace mg::graph {

enum FeatureGroup : int {
  kFootPosition = 0,
  kFootVelocity,
  kTravelVelocity,
  kTrajectoryPosition,
  kTrajectoryFacing,
  kNumFeatureGroups
};

inline constexpr int kFeatureDims = 27;
inline constexpr int kTrajectorySamples = 3;

struct FeatureGroupInfo {
  const char* name;   // JSON / report name, e.g. "foot_position"
  int begin;          // first dimension
  int size;           // dimensions
};
const FeatureGroupInfo& GroupInfo(int group);
// Group of dimension d.
int GroupOfDim(int d);

// Per-group weights (>= 0, finite). Defaults: Holden's demo's ratios.
struct FeatureWeights {
  std::array<double, kNumFeatureGroups> w = {0.75, 1.0, 1.0, 1.0, 1.5};
};
// "weights.foot_velocity: expected a finite value >= 0, got -1"; at least one > 0.
Status ValidateWeights(const FeatureWeights& weights, const std::string& field = "weights");

struct FeatureDatabase {
  int num_frames = 0;                          // = MotionDatabase::num_frames() (global frame index)
  double frame_time = 1.0 / 30.0;              // seconds
  std::array<int, kTrajectorySamples> future_frames = {10, 20, 30};  // F_1..F_3
  std::array<int, 2> feet = {-1, -1};          // ankle joints, foot 0 then foot 1
  std::vector<float> raw;                      // num_frames x kFeatureDims (floor frame, file units, /s)
  std::array<float, kFeatureDims> mean{};      // per dimension, over candidates
  std::array<float, kNumFeatureGroups> scale{};// per group, over candidates
  std::vector<uint8_t> candidate;              // per global frame: 1 = may be matched
  FeatureWeights default_weights;

  const float* row(int global_frame) const { return raw.data() + static_cast<size_t>(global_frame) * kFeatureDims; }
  int num_candidates() const;
  // z = (raw - mean) / scale of one row.
  void Normalize(const float* raw_row, float* out) const;
};

// Builds the features of every frame. Errors: kFailedPrecondition when the
// skeleton has no two legs (core::DetectFootJoints' message) or no clip has a
// candidate frame (every clip shorter than 1 s + 1/3 s + 2 frames).
Result<FeatureDatabase> BuildFeatureDatabase(const MotionDatabase& db);

// Checks a stored feature database against the motion database it claims to
// describe (sizes, feet, future offsets, finite values, candidates); the message
// names the first mismatch.
Status CheckFeatureDatabase(const FeatureDatabase& features, const MotionDatabase& db);

}  // namespace mg::graph
