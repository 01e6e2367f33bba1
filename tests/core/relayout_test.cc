// Relayout (core/relayout.h): every kind keeps every world joint and End Site position
// (up to the stated world change), in memory and after a BVH write / read round trip,
// on a synthetic skeleton with every channel layout the reader accepts (1, 2, 3 rotation
// channels, none, position channels on some axes, a zero-length bone) and on a few real
// clips per kind (bench/relayout_bench covers the whole set). Each kind's own promise
// (static root, OFFSET = first frame, bones along X, +Z up, lengths x F, orders, names)
// is checked separately, and the check itself is shown to catch a wrong pose.
#include "core/relayout.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "core/bvh_reader.h"
#include "core/bvh_writer.h"
#include "core/kinematics.h"
#include "core/test_fixtures.h"
#include "test_data.h"

namespace mg::core {
namespace {

using test::MakeSkeleton;

constexpr double kPi = 3.14159265358979323846;

// Every kind alone and all of them combined, as `mograph convert --relayout` takes them.
const std::vector<std::string> kSpecs = {
    "static-root", "all-channels", "bone-x", "z-up", "scale=2.54", "orders=random", "rename",
    "static-root,all-channels,bone-x,z-up,scale=2.54,orders=random,rename",
    "standard",
    "static-root,all-channels,bone-x,z-up,scale=2.54,orders=random,rename,standard",
};

std::vector<Channel> Ch(const std::string& spec) {  // "Xp Yr ..." (p = position, r = rotation)
  std::vector<Channel> out;
  std::stringstream ss(spec);
  std::string t;
  while (ss >> t) out.push_back(static_cast<Channel>((t[1] == 'r' ? 3 : 0) + (t[0] - 'X')));
  return out;
}

Joint J(const std::string& name, int parent, Eigen::Vector3d offset, const std::string& channels,
        std::optional<Eigen::Vector3d> end_site = std::nullopt) {
  Joint j;
  j.name = name;
  j.parent = parent;
  j.offset = offset;
  j.channels = Ch(channels);
  j.end_site = end_site;
  return j;
}

// A skeleton with every layout the reader accepts, and a motion whose values each
// joint's channels can hold exactly: rotations are products of the listed axes with
// random angles, translations random on the axes with a position channel (OFFSET on the
// others), and a root that travels.
Motion OddLayoutMotion(int frames = 40) {
  auto sk = MakeSkeleton({
      J("root", -1, {1, 2, 3}, "Xp Yp Zp Zr Yr Xr"),
      J("one_rot", 0, {0, 5, 0}, "Yr"),
      J("two_rot_y_pos", 1, {0, 3, 1}, "Zr Yp Xr", Eigen::Vector3d(0, 2, 0)),
      J("no_channels", 2, {1, 1, 0}, "", Eigen::Vector3d(1, 0, 0)),
      J("positions_only", 0, {2, -1, 0}, "Xp Yp Zp"),
      J("rot_after_pos", 4, {0, -4, 0}, "Zp Xr Xp Zr Yp Yr"),
      J("zero_bone", 5, {0, 0, 0}, "Yr Xr Zr", Eigen::Vector3d(0, 0, 2)),
      J("sibling", 5, {0.5, -2, 1}, "Xr Yr Zr", Eigen::Vector3d(0, -1, 0)),
      J("leaf_no_end", 0, {-2, 1, 0}, "Zr Xr Yr"),
  });
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> angle(-kPi, kPi), len(-3, 3);
  Motion m(sk, 1.0 / 30, frames);
  m.set_name("odd");
  for (int f = 0; f < frames; ++f)
    for (int j = 0; j < sk->num_joints(); ++j) {
      Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
      for (Channel c : sk->joint(j).channels)
        if (IsRotation(c)) q = q * Eigen::Quaterniond(Eigen::AngleAxisd(angle(rng), Eigen::Vector3d::Unit(ChannelAxis(c))));
      m.rotation(f, j) = q;
      const int s = sk->translation_slot(j);
      if (s < 0) continue;
      Eigen::Vector3d t = sk->joint(j).offset;
      for (Channel c : sk->joint(j).channels)
        if (!IsRotation(c)) t[ChannelAxis(c)] = len(rng);
      if (j == 0) t += Eigen::Vector3d(0.5 * f, 0, 0.2 * f);  // travel
      m.translation(f, s) = t;
    }
  return m;
}

RelayoutResult Apply(const Motion& m, const std::string& spec, uint64_t seed = 1) {
  auto steps = ParseRelayoutSpec(spec);
  EXPECT_TRUE(steps.ok()) << steps.error().message;
  RelayoutOptions o;
  o.seed = seed;
  auto r = Relayout(m, steps.ok() ? *steps : std::vector<RelayoutStep>{}, o);
  EXPECT_TRUE(r.ok()) << r.error().message;
  return r.ok() ? std::move(r).value() : RelayoutResult{};
}

Motion Reread(const Motion& m, int precision) {
  BvhWriteOptions o;
  o.precision = precision;
  o.keep_position_offsets = true;
  auto r = ParseBvh(FormatBvh(m, o), "relayout");
  EXPECT_TRUE(r.ok()) << r.error().message;
  return r.ok() ? std::move(r).value() : Motion();
}

double Error(const Motion& original, const RelayoutResult& r, const Motion& candidate) {
  auto e = MaxRelayoutError(original, r, candidate);
  EXPECT_TRUE(e.ok()) << e.error().message;
  return e.ok() ? *e : INFINITY;
}

class RelayoutKindTest : public testing::TestWithParam<std::string> {};

TEST_P(RelayoutKindTest, KeepsEveryWorldPositionOnOddLayouts) {
  const Motion m = OddLayoutMotion();
  const double body = MaxFrameExtent(m);
  for (uint64_t seed : {1u, 2u, 3u}) {
    const RelayoutResult r = Apply(m, GetParam(), seed);
    ASSERT_EQ(r.motion.num_frames(), m.num_frames());
    EXPECT_EQ(r.motion.frame_time(), m.frame_time());
    EXPECT_EQ(r.motion.name(), m.name());
    EXPECT_LT(Error(m, r, r.motion), 1e-12 * body) << "in memory, seed " << seed;
    EXPECT_LT(Error(m, r, Reread(r.motion, 17)), 1e-11 * body) << "written and read back, seed " << seed;
    // Every input joint is still there, once.
    std::vector<int> seen;
    for (int s : r.source_joint)
      if (s >= 0) seen.push_back(s);
    std::sort(seen.begin(), seen.end());
    ASSERT_EQ(static_cast<int>(seen.size()), m.num_joints());
    for (int j = 0; j < m.num_joints(); ++j) EXPECT_EQ(seen[j], j);
  }
}

// The real clips the writer's OFFSETs and 8 significant digits must carry within 1e-5
// body lengths (bench/relayout_bench: all 86 cmu clips, largest 2.1e-7 at 8 digits).
TEST_P(RelayoutKindTest, RealClipsSurviveTheFileWithin1e5BodyLengths) {
  const auto files = test::BvhFiles("cmu");
  if (files.empty()) MOGRAPH_DATA_MISSING() << "no BVH data under " << test::DataDir() << " (set MOGRAPH_DATA)";
  for (const auto& path : {files.front(), files[files.size() / 2], files.back()}) {
    auto read = ReadBvhFile(path);
    ASSERT_TRUE(read.ok()) << read.error().message;
    const Motion m = read->Slice(0, 600);
    const RelayoutResult r = Apply(m, GetParam());
    EXPECT_LT(Error(m, r, Reread(r.motion, 8)), 1e-5 * MaxFrameExtent(m)) << path;
  }
}

INSTANTIATE_TEST_SUITE_P(Kinds, RelayoutKindTest, testing::ValuesIn(kSpecs), [](const auto& info) {
  std::string n = info.index == kSpecs.size() - 1 ? std::string("all") : info.param;
  for (char& c : n)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return n;
});

TEST(Relayout, TheCheckSeesAWrongPose) {
  const Motion m = OddLayoutMotion();
  RelayoutResult r = Apply(m, "bone-x");
  Motion bad = r.motion;
  bad.rotation(5, 5) = bad.rotation(5, 5) * Eigen::Quaterniond(Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitZ()));
  EXPECT_GT(Error(m, r, bad), 0.05);
  // A forgotten world change is an error too.
  RelayoutResult z = Apply(m, "z-up");
  z.world_rotation.setIdentity();
  EXPECT_GT(Error(m, z, z.motion), 1.0);
}

TEST(Relayout, StaticRootIsANewConstantRootAboveTheOldOne) {
  const Motion m = OddLayoutMotion();
  const RelayoutResult r = Apply(m, "static-root");
  const Skeleton& sk = r.motion.skeleton();
  ASSERT_EQ(sk.num_joints(), m.num_joints() + 1);
  EXPECT_EQ(r.source_joint[0], -1);
  EXPECT_EQ(sk.joint(0).name, "ROOT");
  EXPECT_EQ(sk.joint(0).channels.size(), 6u);
  EXPECT_EQ(sk.joint(0).offset, Eigen::Vector3d::Zero());
  EXPECT_EQ(sk.parent(1), 0);
  EXPECT_EQ(sk.joint(1).channels, m.skeleton().joint(0).channels);
  for (int f = 0; f < r.motion.num_frames(); ++f) {
    EXPECT_EQ(r.motion.rotation(f, 0).coeffs(), Eigen::Quaterniond::Identity().coeffs());
    EXPECT_EQ(r.motion.translation(f, sk.translation_slot(0)), Eigen::Vector3d::Zero());
    EXPECT_EQ(r.motion.translation(f, sk.translation_slot(1)), m.translation(f, 0));  // the travel stays below
  }
  // A name already taken gets a number.
  const RelayoutResult twice = Apply(m, "static-root,static-root");
  EXPECT_EQ(twice.motion.skeleton().joint(0).name, "ROOT2");
}

TEST(Relayout, AllChannelsGivesSixChannelsAndOffsetsFromTheFirstFrame) {
  const Motion m = OddLayoutMotion();
  const RelayoutResult r = Apply(m, "all-channels");
  const Skeleton& sk = r.motion.skeleton();
  for (int j = 0; j < sk.num_joints(); ++j) {
    ASSERT_EQ(sk.joint(j).channels.size(), 6u) << sk.joint(j).name;
    EXPECT_EQ(sk.translation_slot(j), j);
    EXPECT_EQ(sk.joint(j).offset, m.LocalTranslation(0, j)) << sk.joint(j).name;
    for (int k = 0; k < 3; ++k) EXPECT_EQ(sk.joint(j).channels[k], static_cast<Channel>(k));
  }
  // The OFFSET lines of the file say the first frame's translation.
  BvhWriteOptions o;
  o.precision = 17;
  o.keep_position_offsets = true;
  auto back = ParseBvh(FormatBvh(r.motion, o));
  ASSERT_TRUE(back.ok()) << back.error().message;
  for (int j = 0; j < sk.num_joints(); ++j)
    EXPECT_LT((back->skeleton().joint(j).offset - m.LocalTranslation(0, j)).norm(), 1e-12);
}

TEST(Relayout, BoneXPutsBonesAlongLocalXAndTheZeroPoseNoLongerStands) {
  const Motion m = OddLayoutMotion();
  const RelayoutResult r = Apply(m, "bone-x");
  const Skeleton& sk = r.motion.skeleton();
  // The first child of non-zero length of every joint lies on its parent's +X axis.
  int checked = 0;
  for (int j = 0; j < sk.num_joints(); ++j) {
    for (int k : sk.children(j)) {
      const Eigen::Vector3d t = r.motion.LocalTranslation(0, k);
      if (t.norm() < 1e-9) continue;
      EXPECT_GT(t.x(), 0) << sk.joint(k).name;
      EXPECT_LT(std::hypot(t.y(), t.z()), 1e-12 * t.norm()) << sk.joint(k).name;
      ++checked;
      break;
    }
  }
  EXPECT_GE(checked, 4);
  // Joints gained the channels their new rotations need.
  for (int j = 0; j < sk.num_joints(); ++j) EXPECT_EQ(sk.RotationOrder(j).size(), 3u) << sk.joint(j).name;
  // The all-zero pose differs from the original one (rest poses are not preserved).
  const auto a = m.skeleton().RestPositions(), b = sk.RestPositions();
  double moved = 0;
  for (int j = 0; j < sk.num_joints(); ++j) moved = std::max(moved, (a[j] - b[j]).norm());
  EXPECT_GT(moved, 1.0);
  // The twist comes from the seed.
  EXPECT_NE(Apply(m, "bone-x", 2).motion.rotation(3, 2).coeffs(), r.motion.rotation(3, 2).coeffs());
}

TEST(Relayout, ZUpTurnsTheOldUpIntoPlusZ) {
  const Motion m = OddLayoutMotion();
  const RelayoutResult r = Apply(m, "z-up");
  EXPECT_LT((r.world_rotation * Eigen::Vector3d::UnitY() - Eigen::Vector3d::UnitZ()).norm(), 1e-15);
  EXPECT_LT((r.world_rotation * Eigen::Vector3d::UnitZ() + Eigen::Vector3d::UnitY()).norm(), 1e-15);
  for (int f = 0; f < m.num_frames(); f += 7) {
    const Eigen::Vector3d a = ForwardKinematics(m, f).positions[3], b = ForwardKinematics(r.motion, f).positions[3];
    EXPECT_NEAR(b.z(), a.y(), 1e-12);
    EXPECT_NEAR(b.y(), -a.z(), 1e-12);
    EXPECT_NEAR(b.x(), a.x(), 1e-12);
  }
  // Only the root changed layout (its rotation and translation are premultiplied).
  for (int j = 1; j < m.num_joints(); ++j) EXPECT_EQ(r.motion.skeleton().joint(j).channels, m.skeleton().joint(j).channels);
}

TEST(Relayout, ScaleMultipliesEveryLength) {
  const Motion m = OddLayoutMotion();
  const RelayoutResult r = Apply(m, "scale=2.54");
  EXPECT_EQ(r.world_scale, 2.54);
  for (int j = 0; j < m.num_joints(); ++j) {
    EXPECT_LT((r.motion.skeleton().joint(j).offset - 2.54 * m.skeleton().joint(j).offset).norm(), 1e-12);
    if (m.skeleton().joint(j).end_site) {
      EXPECT_LT((*r.motion.skeleton().joint(j).end_site - 2.54 * *m.skeleton().joint(j).end_site).norm(), 1e-12);
    }
  }
  EXPECT_NEAR(MaxFrameExtent(r.motion), 2.54 * MaxFrameExtent(m), 1e-9);
}

TEST(Relayout, OrdersRandomChangesOrdersAndChannelPlacesBySeed) {
  const Motion m = OddLayoutMotion();
  const RelayoutResult a = Apply(m, "orders=random", 1), b = Apply(m, "orders=random", 1),
                       c = Apply(m, "orders=random", 5);
  int changed = 0, positions_after = 0;
  std::set<std::string> orders;
  for (int j = 0; j < m.num_joints(); ++j) {
    const Joint& ja = a.motion.skeleton().joint(j);
    EXPECT_EQ(ja.channels, b.motion.skeleton().joint(j).channels) << "same seed, same layout";
    changed += ja.channels != m.skeleton().joint(j).channels;
    const std::string order = a.motion.skeleton().RotationOrder(j);
    if (order.size() == 3) orders.insert(order);
    if (!ja.channels.empty() && !IsRotation(ja.channels.back()) && a.motion.skeleton().RotationOrder(j).size() > 0)
      ++positions_after;
  }
  EXPECT_GE(changed, 4);
  EXPECT_GE(orders.size(), 3u);
  EXPECT_GE(positions_after, 1);
  bool differs = false;
  for (int j = 0; j < m.num_joints(); ++j)
    differs = differs || a.motion.skeleton().joint(j).channels != c.motion.skeleton().joint(j).channels;
  EXPECT_TRUE(differs) << "another seed, another layout";
  // The 2-channel joint got 3 (a 2-axis rotation in another order is not the same rotation).
  EXPECT_EQ(a.motion.skeleton().RotationOrder(2).size(), 3u);
  EXPECT_EQ(a.motion.skeleton().RotationOrder(1), "Y");
}

TEST(Relayout, RenameLeavesNoNameAndKeepsThemUnique) {
  const Motion m = OddLayoutMotion();
  const RelayoutResult r = Apply(m, "rename");
  std::set<std::string> names;
  for (const Joint& j : r.motion.skeleton().joints()) {
    names.insert(j.name);
    EXPECT_EQ(m.skeleton().Find(j.name), -1) << j.name;
    EXPECT_EQ(j.name[0], 'x');
  }
  EXPECT_EQ(static_cast<int>(names.size()), m.num_joints());
  EXPECT_NE(r.motion.skeleton().joint(0).name, "x0");  // numbered in a random order
}

TEST(Relayout, KindsComposeInTheGivenOrder) {
  const Motion m = OddLayoutMotion();
  // z-up then static-root: the new root is unrotated, the old one carries the turn;
  // static-root then z-up: the static root carries a constant 90-degree rotation.
  const RelayoutResult a = Apply(m, "z-up,static-root"), b = Apply(m, "static-root,z-up");
  EXPECT_LT(AngleBetween(a.motion.rotation(0, 0), Eigen::Quaterniond::Identity()), 1e-15);
  EXPECT_NEAR(AngleBetween(b.motion.rotation(0, 0), Eigen::Quaterniond::Identity()), kPi / 2, 1e-12);
  EXPECT_NEAR(AngleBetween(b.motion.rotation(9, 0), b.motion.rotation(0, 0)), 0, 1e-15);
  EXPECT_LT(Error(m, a, a.motion), 1e-12 * MaxFrameExtent(m));
  EXPECT_LT(Error(m, b, b.motion), 1e-12 * MaxFrameExtent(m));
  const RelayoutResult s = Apply(m, "scale=2,z-up,scale=0.25");
  EXPECT_EQ(s.world_scale, 0.5);
}

TEST(RelayoutSpec, ParsesKindsAndNamesThem) {
  auto s = ParseRelayoutSpec(" static-root, all-channels,bone-x ,z-up,scale=0.01,orders=random,rename");
  ASSERT_TRUE(s.ok()) << s.error().message;
  ASSERT_EQ(s->size(), 7u);
  EXPECT_EQ((*s)[4].kind, RelayoutKind::kScale);
  EXPECT_EQ((*s)[4].scale, 0.01);
  EXPECT_EQ(RelayoutSpecName(*s), "static-root,all-channels,bone-x,z-up,scale=0.01,orders=random,rename");
}

TEST(RelayoutSpec, RejectsEachBadItemWithItsPlace) {
  struct Bad {
    std::string spec, message;
  };
  for (const Bad& b : std::vector<Bad>{
           {"", "expected a comma-separated list of kinds"},
           {"bone-y", "item 1 'bone-y': unknown kind, expected one of static-root"},
           {"rename,,z-up", "item 2 '': unknown kind"},
           {"z-up,", "item 2 '': unknown kind"},
           {"scale=", "item 1 'scale=': expected a number after 'scale='"},
           {"scale=2x", "expected a number after 'scale=', got '2x'"},
           {"scale=nan", "expected a number after 'scale='"},
           {"z-up,scale=0", "item 2 'scale=0': expected a scale factor in [1e-06, 1e+06], got 0"},
           {"scale=-1", "expected a scale factor"},
           {"scale=1e300", "expected a scale factor"},
       }) {
    auto r = ParseRelayoutSpec(b.spec);
    ASSERT_FALSE(r.ok()) << b.spec;
    EXPECT_NE(r.error().message.find(b.message), std::string::npos) << b.spec << ": " << r.error().message;
  }
}

TEST(Relayout, RejectsAMotionWithoutSkeletonAndABadScale) {
  EXPECT_FALSE(Relayout(Motion(), std::vector<RelayoutStep>{}).ok());
  RelayoutStep s;
  s.kind = RelayoutKind::kScale;
  s.scale = 0;
  auto r = Relayout(OddLayoutMotion(), std::vector<RelayoutStep>{s});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("scale factor"), std::string::npos);
}

}  // namespace
}  // namespace mg::core
