// Mirroring on any layout (issue 10 + core/mirror.h): the same clip in every layout of
// `mograph convert --relayout` (core/relayout.h: static root, 6 channels on every joint,
// bones along local X, Z up, other units, random Euler orders, meaningless names, the
// cmu/-like standard layout, and all of them combined) must mirror to the same motion.
// Two routes: what the build's --mirror does (graph/mirrored_clips.cc: the canonical form
// of core/source_layout.h, then FindMirror / MirrorMotion with +Y up), and FindMirror /
// MirrorMotion on the relayouted clip as it is, with its own up axis (not for layouts
// whose bones are constant position channels: FindMirror sees bones in OFFSETs only).
// For each, per layout:
// - the pairing is the original's through the relayout's joint map (left and right from
//   geometry, not names);
// - every joint of the mirrored clip is where the reflection puts its partner;
// - the mirrored clip is the original's mirrored clip (the same motion, up to the choice
//   of the vertical mirror plane, which is undone on both sides).
// On the generated walk (a symmetric skeleton: exact) and on real cmu/ clips (within the
// skeleton's own left/right bone asymmetry for the second check only).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "core/body_analysis.h"
#include "core/bvh_reader.h"
#include "core/kinematics.h"
#include "core/locomotion_generator.h"
#include "core/mirror.h"
#include "core/relayout.h"
#include "core/source_layout.h"
#include "test_data.h"

namespace mg::core {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

const char* const kSpecs[] = {
    "static-root", "all-channels", "bone-x", "z-up", "scale=2.54", "orders=random", "rename", "standard",
    "static-root,all-channels,bone-x,z-up,scale=2.54,orders=random,rename",
    "static-root,all-channels,bone-x,z-up,scale=2.54,orders=random,rename,standard",
};

Vector3d Reflect(const Vector3d& v, const Vector3d& n) { return v - 2 * v.dot(n) * n; }

// A clip in some layout, mirrored: its world positions, and how its world and joints
// relate to the original's: world = T * original world, joint j is original joint src[j].
struct Mirrored {
  MirrorMap map;
  std::vector<Vector3d> clip, mirrored;  // world positions [f * n + j]
  std::vector<int> src;
  Matrix3d T = Matrix3d::Identity();
  std::string error;
};

Mirrored MirrorOf(const Motion& m, const Vector3d& up, std::vector<int> src, const Matrix3d& T) {
  Mirrored out;
  out.src = std::move(src);
  out.T = T;
  auto map = FindMirror(m.skeleton(), up);
  if (!map.ok()) {
    out.error = map.error().message;
    return out;
  }
  out.map = *map;
  auto mm = MirrorMotion(m, *map);
  if (!mm.ok()) {
    out.error = mm.error().message;
    return out;
  }
  out.clip = GlobalPositions(m);
  out.mirrored = GlobalPositions(*mm);
  return out;
}

// The build's route: canonical form (Y up, travel joint as root, bones as OFFSETs), then
// the mirror with +Y up. Joint map and world change composed with the relayout's.
Mirrored ThroughCanonical(const Motion& m, const std::vector<int>& src, const Matrix3d& T) {
  auto analysis = AnalyzeBody({&m});
  if (!analysis.ok()) return {{}, {}, {}, {}, Matrix3d::Identity(), analysis.error().message};
  auto canonical = ToCanonical(m, *analysis);
  if (!canonical.ok()) return {{}, {}, {}, {}, Matrix3d::Identity(), canonical.error().message};
  std::vector<int> csrc;
  for (int s : canonical->layout.source_of) csrc.push_back(s >= 0 ? src[s] : -1);
  return MirrorOf(canonical->motion, Vector3d::UnitY(), csrc,
                  canonical->layout.to_y_up.toRotationMatrix() * T);
}

// A joint below the root whose position channels never change: its bone is in the
// channels, not in its OFFSET.
bool BonesInPositionChannels(const Motion& m) {
  const Skeleton& sk = m.skeleton();
  for (int j : sk.translated_joints()) {
    if (sk.parent(j) < 0) continue;
    const int slot = sk.translation_slot(j);
    bool constant = true;
    for (int f = 1; f < m.num_frames() && constant; ++f) constant = m.translation(f, slot) == m.translation(0, slot);
    if (constant) return true;
  }
  return false;
}

struct Errors {
  bool same_pairs = true;
  double self = 0;    // |mirrored(j) - S clip(partner(j))|, body lengths
  double vs_original = 0;  // |T^-1 S' mirrored(j) - S mirrored_original(src(j))|, body lengths
};

// `ref`: the original clip mirrored (in its own layout); `got`: a layout of it mirrored.
Errors Compare(const Mirrored& ref, const Mirrored& got, int frames, double body_length) {
  Errors e;
  const int n = static_cast<int>(got.src.size()), n0 = static_cast<int>(ref.src.size());
  const double scale = std::cbrt(got.T.determinant());
  const Matrix3d Tinv = got.T.inverse();
  for (int j = 0; j < n; ++j) {
    const int s = got.src[j];
    if (s < 0) continue;
    const int ps = got.src[got.map.partner[j]];
    if (ps != ref.map.partner[s]) e.same_pairs = false;
  }
  for (int f = 0; f < frames; ++f)
    for (int j = 0; j < n; ++j) {
      const Vector3d m = got.mirrored[f * n + j];
      e.self = std::max(e.self, (m - Reflect(got.clip[f * n + got.map.partner[j]], got.map.normal)).norm() / scale);
      const int s = got.src[j];
      if (s < 0) continue;
      const Vector3d back = Tinv * Reflect(m, got.map.normal);
      const Vector3d want = Reflect(ref.mirrored[f * n0 + s], ref.map.normal);
      e.vs_original = std::max(e.vs_original, (back - want).norm());
    }
  e.self /= body_length;
  e.vs_original /= body_length;
  return e;
}

// The original's own mirror error (its skeleton's left/right bone asymmetry, 0 for a
// symmetric one) bounds what may differ between layouts: a layout whose bones are
// position channels (all-channels, mirrored as it is) mirrors a joint onto its
// partner's bone, so it gives the exact reflection of the partner, where a layout with
// OFFSET bones keeps each joint's own bone lengths; the two differ by that asymmetry.
// The build's route (canonical form: OFFSET bones in every layout) must give the
// original's mirrored clip to rounding.
constexpr double kExact = 1e-9;  // body lengths

void CheckLayouts(const Motion& original, const std::string& what) {
  auto body = AnalyzeBody({&original});
  ASSERT_TRUE(body.ok()) << body.error().message;
  const double bl = body->body.body_length;
  std::vector<int> identity(original.num_joints());
  for (int j = 0; j < original.num_joints(); ++j) identity[j] = j;
  const Mirrored ref = MirrorOf(original, Vector3d::UnitY(), identity, Matrix3d::Identity());
  ASSERT_TRUE(ref.error.empty()) << what << ": " << ref.error;
  const double asymmetry = Compare(ref, ref, original.num_frames(), bl).self;
  std::printf("[ mirror ] %s: %d pairs, the original's own mirror error %.2e bl (bone asymmetry)\n", what.c_str(),
              ref.map.pairs, asymmetry);
  for (const char* spec : kSpecs) {
    SCOPED_TRACE(what + " --relayout " + spec);
    auto steps = ParseRelayoutSpec(spec);
    ASSERT_TRUE(steps.ok());
    auto r = Relayout(original, *steps);
    ASSERT_TRUE(r.ok()) << r.error().message;
    const Matrix3d A = r->world_scale * r->world_rotation;
    const Vector3d up = r->world_rotation * Vector3d::UnitY();
    for (const bool build_route : {true, false}) {
      // FindMirror reads bones from the skeleton (OFFSETs); a layout that keeps its bones
      // in position channels (all-channels) shows it none, so only the canonical form
      // (which makes them OFFSETs, as the build does) is mirrored there.
      if (!build_route && BonesInPositionChannels(r->motion)) continue;
      const Mirrored got = build_route ? ThroughCanonical(r->motion, r->source_joint, A)
                                       : MirrorOf(r->motion, up, r->source_joint, A);
      const char* route = build_route ? "canonical (build --mirror)" : "as it is";
      ASSERT_TRUE(got.error.empty()) << route << ": " << got.error;
      const Errors e = Compare(ref, got, original.num_frames(), bl);
      std::printf("[ mirror ] %s %-78s %-27s pairs %s, self %.2e, vs the original's mirror %.2e bl\n", what.c_str(),
                  spec, route, e.same_pairs ? "same" : "DIFFER", e.self, e.vs_original);
      EXPECT_TRUE(e.same_pairs) << route << ": the pairing is not the original's";
      EXPECT_LE(e.self, asymmetry + kExact) << route;
      EXPECT_LE(e.vs_original, (build_route ? 0 : asymmetry) + kExact) << route;
    }
  }
}

TEST(MirrorLayoutsTest, GeneratedWalkInEveryLayout) {
  CheckLayouts(GenerateWalk({"walk_left", 30, false, 2.0}), "generated walk_left_30");
}

// Two cmu/ clips (the first and the middle one), 120 frames each after the T-pose frame.
TEST(MirrorLayoutsTest, RealClipsInEveryLayout) {
  const auto files = test::BvhFiles("cmu");
  if (files.empty()) MOGRAPH_DATA_MISSING() << "cmu/ clips";
  for (size_t i : {size_t{0}, files.size() / 2}) {
    auto m = ReadBvhFile(files[i]);
    ASSERT_TRUE(m.ok()) << m.error().message;
    CheckLayouts(m->Slice(1, 121), "cmu/" + files[i].filename().string());
  }
}

// The other real folders' skeletons (Daz/Poser: 43 joints with eyes and fingers;
// 3ds Max: mixed Euler orders), their first clip.
TEST(MirrorLayoutsTest, OtherRealFoldersInEveryLayout) {
  int found = 0;
  for (const char* set : {"cmu_daz", "cmu_max"}) {
    const auto files = test::BvhFiles(set);
    if (files.empty()) continue;
    ++found;
    auto m = ReadBvhFile(files.front());
    ASSERT_TRUE(m.ok()) << m.error().message;
    CheckLayouts(m->Slice(0, 120), std::string(set) + "/" + files.front().filename().string());
  }
  if (found == 0) MOGRAPH_DATA_MISSING() << "cmu_daz/ and cmu_max/ clips";
}

}  // namespace
}  // namespace mg::core
