// Left-right mirroring (core/mirror.h): the mirror plane and the joint pairing
// come from the skeleton's geometry (renamed joints and a rest layout turned by
// 90 degrees give the same pairing), every joint of a mirrored clip is where the
// reflection puts its partner, mirroring twice gives the clip back, a left turn
// becomes a right turn, an asymmetric skeleton is refused, the real cmu/
// skeleton is paired, and a layout whose rest pose is not a standing figure (bones
// along each joint's local X) mirrors to the same world motion.
#include "core/mirror.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "core/bvh_reader.h"
#include "core/kinematics.h"
#include "core/locomotion_generator.h"
#include "core/travel.h"
#include "test_data.h"
#include "tests/core/layout_variants.h"

namespace mg::core {
namespace {

using Eigen::Quaterniond;
using Eigen::Vector3d;

const Vector3d kUp = Vector3d::UnitY();

// The same clip on a skeleton whose joints are renamed and whose rest layout is
// turned by `yaw` about +Y (offsets, local rotations and root translation conjugated),
// so every world position is turned by yaw.
Motion Relaid(const Motion& m, double yaw) {
  const Quaterniond r(Eigen::AngleAxisd(yaw, kUp));
  std::vector<Joint> joints = m.skeleton().joints();
  for (size_t j = 0; j < joints.size(); ++j) {
    std::string name = std::to_string((j * 7) % 101);
    name.insert(name.begin(), 'n');
    joints[j].name = name;
    joints[j].offset = r * joints[j].offset;
    if (joints[j].end_site) joints[j].end_site = r * *joints[j].end_site;
  }
  auto sk = Skeleton::Create(joints);
  EXPECT_TRUE(sk.ok());
  auto skp = std::make_shared<const Skeleton>(std::move(sk.value()));
  Motion out(skp, m.frame_time(), m.num_frames());
  for (int f = 0; f < m.num_frames(); ++f) {
    for (int j = 0; j < m.num_joints(); ++j) out.rotation(f, j) = r * m.rotation(f, j) * r.conjugate();
    for (int s = 0; s < m.num_slots(); ++s) out.translation(f, s) = r * m.translation(f, s);
  }
  return out;
}

// `slack`: how far from exact the skeleton's own symmetry is (0 for a symmetric
// one; real skeletons' left and right offsets differ by up to map.max_error).
void ExpectMirrored(const Motion& m, const MirrorMap& map, double slack = 0) {
  auto mm = MirrorMotion(m, map);
  ASSERT_TRUE(mm.ok()) << mm.error().message;
  const double bl = m.skeleton().CharacteristicLength();
  const std::vector<Vector3d> a = GlobalPositions(m), b = GlobalPositions(*mm);
  const int n = m.num_joints();
  const Vector3d nv = map.normal;
  double worst = 0;
  for (int f = 0; f < m.num_frames(); ++f)
    for (int j = 0; j < n; ++j) {
      const Vector3d p = a[f * n + map.partner[j]];
      worst = std::max(worst, (b[f * n + j] - (p - 2 * p.dot(nv) * nv)).norm());
    }
  EXPECT_LT(worst, 1e-9 * bl + slack);
  // Twice: the clip back.
  auto back = MirrorMotion(*mm, map);
  ASSERT_TRUE(back.ok());
  const std::vector<Vector3d> c = GlobalPositions(*back);
  double again = 0;
  for (size_t i = 0; i < a.size(); ++i) again = std::max(again, (a[i] - c[i]).norm());
  EXPECT_LT(again, 1e-9 * bl);
}

// Heading change over the clip (radians, signed), from its travel direction.
double Turn(const Motion& m) {
  const FloorTrajectory tr = ComputeFloorTrajectory(m, EstimateTravelFrame({&m}));
  const int n = static_cast<int>(tr.position.size());
  const Eigen::Vector2d d0 = tr.position[10] - tr.position[0], d1 = tr.position[n - 1] - tr.position[n - 11];
  return std::remainder(std::atan2(d1.x(), d1.y()) - std::atan2(d0.x(), d0.y()), 2 * M_PI);
}

TEST(MirrorTest, GeneratedWalkIsMirroredByGeometry) {
  const Motion walk = GenerateWalk({"walk_left", 30, false, 4.0});
  auto map = FindMirror(walk.skeleton(), kUp);
  ASSERT_TRUE(map.ok()) << map.error().message;
  EXPECT_GE(map->pairs, 4);  // hips, knees, ankles, arms at least
  EXPECT_NEAR(std::abs(map->normal.dot(kUp)), 0.0, 1e-9);
  for (int j = 0; j < walk.num_joints(); ++j) EXPECT_EQ(map->partner[map->partner[j]], j);
  EXPECT_EQ(map->partner[0], 0);
  ExpectMirrored(walk, *map);
  // A left turn becomes a right turn of the same size.
  auto mm = MirrorMotion(walk, *map);
  ASSERT_TRUE(mm.ok());
  const double t0 = Turn(walk), t1 = Turn(*mm);
  EXPECT_GT(std::abs(t0), 0.5);
  EXPECT_NEAR(t1, -t0, 1e-6);
}

TEST(MirrorTest, NamesAndRestLayoutDoNotMatter) {
  const Motion walk = GenerateWalk({"walk_left", 30, false, 2.0});
  auto ref = FindMirror(walk.skeleton(), kUp);
  ASSERT_TRUE(ref.ok());
  const Motion turned = Relaid(walk, M_PI / 2);
  auto map = FindMirror(turned.skeleton(), kUp);
  ASSERT_TRUE(map.ok()) << map.error().message;
  EXPECT_EQ(map->partner, ref->partner);
  const Vector3d want = Quaterniond(Eigen::AngleAxisd(M_PI / 2, kUp)) * ref->normal;
  EXPECT_NEAR(std::abs(map->normal.dot(want)), 1.0, 1e-9);
  ExpectMirrored(turned, *map);
}

// Three alike limbs under a joint that is its own image (a middle one on the plane,
// one to each side): the rest pose decides which is whose image. The left limb, listed
// first, must pair with the right one, not with itself.
TEST(MirrorTest, ThreeAlikeLimbsUnderAMidlineJointArePairedByTheRestPose) {
  std::string limbs;
  for (const char* l : {"l -10 -10 0", "m 0 -10 10", "r 10 -10 0"}) {
    const std::string name(1, l[0]);
    limbs += "  JOINT " + name + "\n  {\n    OFFSET " + std::string(l + 2) +
             "\n    CHANNELS 3 Zrotation Xrotation Yrotation\n    JOINT " + name +
             "2\n    {\n      OFFSET 0 -20 0\n      CHANNELS 3 Zrotation Xrotation Yrotation\n"
             "      End Site\n      {\n        OFFSET 0 -5 0\n      }\n    }\n  }\n";
  }
  std::string zeros = "0";
  for (int i = 1; i < 6 + 6 * 3; ++i) zeros += " 0";
  auto m = ParseBvh("HIERARCHY\nROOT a\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation "
                    "Xrotation Yrotation\n" + limbs + "}\nMOTION\nFrames: 1\nFrame Time: 0.0333333\n" + zeros + "\n",
                    "three_limbs");
  ASSERT_TRUE(m.ok()) << m.error().message;
  const Skeleton& sk = m->skeleton();
  auto joint = [&](const std::string& name) {
    for (int j = 0; j < sk.num_joints(); ++j)
      if (sk.joint(j).name == name) return j;
    return -1;
  };
  auto map = FindMirror(sk, kUp);
  ASSERT_TRUE(map.ok()) << map.error().message;
  EXPECT_EQ(map->partner[joint("l")], joint("r"));
  EXPECT_EQ(map->partner[joint("l2")], joint("r2"));
  EXPECT_EQ(map->partner[joint("m")], joint("m"));
  EXPECT_EQ(map->pairs, 2);  // l-r and l2-r2
}

TEST(MirrorTest, AsymmetricSkeletonIsRefused) {
  const Motion walk = GenerateWalk({"walk", 0, false, 1.0});
  auto map = FindMirror(walk.skeleton(), kUp);
  ASSERT_TRUE(map.ok());
  // Lengthen one shin by 20 %.
  std::vector<Joint> joints = walk.skeleton().joints();
  int shin = -1;
  for (int j = 0; j < walk.num_joints(); ++j)
    if (map->partner[j] != j && walk.skeleton().parent(j) > 0 && walk.skeleton().parent(walk.skeleton().parent(j)) == 0 &&
        joints[j].offset.norm() > 0.15 * walk.skeleton().CharacteristicLength())
      shin = j;
  ASSERT_GE(shin, 0);
  joints[shin].offset *= 1.2;
  auto sk = Skeleton::Create(joints);
  ASSERT_TRUE(sk.ok());
  auto bad = FindMirror(*sk, kUp);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().code, ErrorCode::kFailedPrecondition);
  EXPECT_NE(bad.error().message.find("mirror image"), std::string::npos) << bad.error().message;
  // A map for another skeleton is refused.
  MirrorMap wrong = *map;
  wrong.partner.pop_back();
  EXPECT_FALSE(MirrorMotion(walk, wrong).ok());
}

TEST(MirrorTest, RealSkeletonsArePaired) {
  for (const char* set : {"cmu", "cmu_daz", "cmu_max"}) {
    const auto files = test::BvhFiles(set);
    if (files.empty()) continue;
    SCOPED_TRACE(set);
    auto m = ReadBvhFile(files.front());
    ASSERT_TRUE(m.ok()) << m.error().message;
    auto map = FindMirror(m->skeleton(), kUp);
    ASSERT_TRUE(map.ok()) << map.error().message;
    EXPECT_GE(map->pairs, 8);
    EXPECT_LT(map->max_error, 0.03 * m->skeleton().CharacteristicLength());
    std::printf("[ info ] %s: %d pairs, largest offset asymmetry %.3f units\n", set, map->pairs, map->max_error);
    ExpectMirrored(m->Slice(0, 60), *map, 10 * map->max_error);
  }
}

// Bones along local X: the all-zero pose is no standing figure and left and right
// legs have the same OFFSETs, so the pairing comes from shapes and bone lengths and
// the A_j alignment. The mirrored clip's world positions equal those of the same clip
// mirrored in its standing layout (up to the choice of the vertical plane: compared
// after the plane's own reflection), and the left turn becomes a right turn.
TEST(MirrorTest, BonesAlongLocalXMirrorTheSameWorldMotion) {
  const Motion walk = GenerateWalk({"walk_left", 30, false, 3.0});
  const Motion bx = test::BoneX(walk);
  auto ref = FindMirror(walk.skeleton(), kUp);
  auto map = FindMirror(bx.skeleton(), kUp);
  ASSERT_TRUE(ref.ok()) << ref.error().message;
  ASSERT_TRUE(map.ok()) << map.error().message;
  EXPECT_EQ(map->partner, ref->partner);
  EXPECT_NEAR(std::abs(map->normal.dot(kUp)), 0.0, 1e-9);
  ExpectMirrored(bx, *map);
  auto a = MirrorMotion(walk, *ref);
  auto b = MirrorMotion(bx, *map);
  ASSERT_TRUE(a.ok() && b.ok());
  // Both are mirror images of one motion: a reflected across ref's plane, b across
  // map's. Reflecting both back gives the same positions, so a == R b with R the
  // rotation S_ref S_map about up.
  const Vector3d n1 = ref->normal, n2 = map->normal;
  const std::vector<Vector3d> pa = GlobalPositions(*a), pb = GlobalPositions(*b);
  double worst = 0;
  for (size_t i = 0; i < pa.size(); ++i) {
    Vector3d v = pb[i];
    v = v - 2 * v.dot(n2) * n2;
    v = v - 2 * v.dot(n1) * n1;
    worst = std::max(worst, (pa[i] - v).norm());
  }
  EXPECT_LT(worst, 1e-9 * walk.skeleton().CharacteristicLength());
  EXPECT_NEAR(Turn(*b), -Turn(bx), 1e-6);
}

TEST(MirrorTest, RealClipInBonesAlongXLayoutIsMirrored) {
  const auto files = test::BvhFiles("cmu");
  if (files.empty()) MOGRAPH_DATA_MISSING() << "cmu/ clips";
  auto m = ReadBvhFile(files.front());
  ASSERT_TRUE(m.ok()) << m.error().message;
  const Motion bx = test::BoneX(m->Slice(0, 60));
  auto map = FindMirror(bx.skeleton(), kUp);
  ASSERT_TRUE(map.ok()) << map.error().message;
  auto std_map = FindMirror(m->skeleton(), kUp);
  ASSERT_TRUE(std_map.ok());
  EXPECT_EQ(map->partner, std_map->partner);
  ExpectMirrored(bx, *map, 10 * map->max_error);
}

}  // namespace
}  // namespace mg::core
