// Body facts read from the frames, and the canonical form: on the generated walk (known
// geometry: Y up, 174 cm tall, left = +X when facing +Z) and on variants of it made here
// by hand (Z up, X up upside down, a static root above the hips, bones along local X),
// which must give the same facts and, in canonical form, the same world positions.
#include <gtest/gtest.h>

#include <cmath>

#include "core/body_analysis.h"
#include "core/bvh_reader.h"
#include "core/kinematics.h"
#include "core/locomotion_generator.h"
#include "core/rotation.h"
#include "core/source_layout.h"
#include "tests/core/layout_variants.h"
#include "tests/test_data.h"

namespace mg::core {
namespace {

using test::BoneX;
using test::MaxJointDistance;
using test::RotateWorld;
using test::WithStaticRoot;

Motion Walk(double turn = 0) {
  WalkSpec spec;
  spec.name = "walk";
  spec.turn_rate_deg_s = turn;
  return GenerateWalk(spec);
}

TEST(BodyAnalysisTest, GeneratedWalkFacts) {
  const Motion m = Walk();
  auto a = AnalyzeBody({&m});
  ASSERT_TRUE(a.ok()) << a.error().message;
  EXPECT_EQ(a->body.up_axis, "+Y");
  EXPECT_EQ(m.skeleton().joint(a->body.travel_joint).name, "Hips");
  EXPECT_EQ(a->canonical_root, 0);
  // 174 cm head top (the generated head End Site is the crown): the body length is the
  // standing height. Units per metre come from the legs (the file is in cm): within 5 %.
  EXPECT_NEAR(a->body.body_length, 174, 174 * 0.05);
  EXPECT_EQ(a->units_reason, "legs");
  EXPECT_NEAR(a->body.units_per_metre, 100, 5);
  ASSERT_TRUE(a->body.feet.has_value());
  EXPECT_EQ(m.skeleton().joint(a->body.feet->feet[0].leg_root).name, "LeftUpLeg");
  EXPECT_EQ(m.skeleton().joint(a->body.feet->feet[1].leg_root).name, "RightUpLeg");
  EXPECT_EQ(m.skeleton().joint(a->body.feet->feet[0].ankle()).name, "LeftFoot");
  // Walks forward along the hips' local +Z.
  EXPECT_GT(a->body.forward_local.z(), 0.95);
  for (int j = 0; j < m.num_joints(); ++j) EXPECT_FALSE(a->static_joint[j]) << j;
}

TEST(BodyAnalysisTest, UpAxisFromFramesAnyOrientation) {
  const Motion m = Walk(30);
  struct Case {
    Eigen::Quaterniond world;  // Y-up world -> file world
    const char* label;
  };
  const double h = M_PI / 2;
  const Case cases[] = {
      {Eigen::Quaterniond(Eigen::AngleAxisd(h, Eigen::Vector3d::UnitX())), "+Z"},
      {Eigen::Quaterniond(Eigen::AngleAxisd(-h, Eigen::Vector3d::UnitX())), "-Z"},
      {Eigen::Quaterniond(Eigen::AngleAxisd(-h, Eigen::Vector3d::UnitZ())), "+X"},
      {Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ())), "-Y"},
  };
  auto ref = AnalyzeBody({&m});
  ASSERT_TRUE(ref.ok());
  for (const Case& c : cases) {
    const Motion v = RotateWorld(m, c.world);
    auto a = AnalyzeBody({&v});
    ASSERT_TRUE(a.ok()) << a.error().message;
    EXPECT_EQ(a->body.up_axis, c.label) << a->up_reason;
    EXPECT_NEAR(a->body.body_length, ref->body.body_length, 1e-6 * ref->body.body_length);
    ASSERT_TRUE(a->body.feet.has_value());
    EXPECT_EQ(a->body.feet->feet[0].leg_root, ref->body.feet->feet[0].leg_root) << c.label;
    // Up maps to +Y.
    EXPECT_NEAR((a->to_y_up * (c.world * Eigen::Vector3d::UnitY())).y(), 1.0, 1e-12);
  }
  // Stated: +Z on the Z-up file.
  const Motion z = RotateWorld(m, cases[0].world);
  auto stated = AnalyzeBody({&z}, UpAxis::kZ);
  ASSERT_TRUE(stated.ok());
  EXPECT_EQ(stated->body.up_axis, "+Z");
}

TEST(BodyAnalysisTest, StaticRootIsFoldedIntoTheTravelJoint) {
  const Motion m = Walk();
  const Motion v = WithStaticRoot(m);
  auto a = AnalyzeBody({&v});
  ASSERT_TRUE(a.ok()) << a.error().message;
  EXPECT_TRUE(a->static_joint[0]);
  EXPECT_EQ(v.skeleton().joint(a->canonical_root).name, "Hips");
  EXPECT_EQ(v.skeleton().joint(a->body.travel_joint).name, "Hips");
  auto c = ToCanonical(v, a.value());
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_FALSE(c->layout.identity);
  EXPECT_EQ(c->motion.num_joints(), m.num_joints());
  EXPECT_EQ(c->motion.skeleton().joint(0).name, "Hips");
  EXPECT_LT(MaxJointDistance(v, c->motion), 1e-9);
  // And back: the static root is there again, every joint where it was.
  auto back = FromCanonical(c->motion, c->layout);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->num_joints(), v.num_joints());
  EXPECT_LT(MaxJointDistance(v, back.value()), 1e-9);
  for (int f = 0; f < back->num_frames(); ++f) EXPECT_TRUE(back->rotation(f, 0).isApprox(Eigen::Quaterniond::Identity()));
}

TEST(BodyAnalysisTest, BonesAlongXGiveTheSameFacts) {
  const Motion m = Walk(-30);
  const Motion v = BoneX(m);
  ASSERT_LT(MaxJointDistance(m, v), 1e-9);  // the variant is the same motion
  auto ref = AnalyzeBody({&m});
  auto a = AnalyzeBody({&v});
  ASSERT_TRUE(ref.ok() && a.ok());
  EXPECT_EQ(a->body.up_axis, "+Y");
  EXPECT_NEAR(a->body.body_length, ref->body.body_length, 1e-9 * ref->body.body_length);
  ASSERT_TRUE(a->body.feet.has_value());
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(a->body.feet->feet[k].leg_root, ref->body.feet->feet[k].leg_root);
    EXPECT_EQ(a->body.feet->feet[k].joints, ref->body.feet->feet[k].joints);
  }
  // The facing axis is in the joint's own (changed) frame, the world facing is the same.
  const Eigen::Vector3d fr = m.rotation(10, 0) * ref->body.forward_local;
  const Eigen::Vector3d fv = v.rotation(10, 0) * a->body.forward_local;
  EXPECT_LT((fr - fv).norm(), 1e-6);
  // The rest pose of the variant does not stand: the old rest-pose rule finds no legs
  // or other ones, the facts still do.
  EXPECT_NE(v.skeleton().CharacteristicLength(), m.skeleton().CharacteristicLength());
}

TEST(BodyAnalysisTest, CanonicalFormRoundTripsZUp) {
  const Motion m = Walk(60);
  const Motion v = RotateWorld(m, Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX())));
  auto a = AnalyzeBody({&v});
  ASSERT_TRUE(a.ok());
  auto c = ToCanonical(v, a.value());
  ASSERT_TRUE(c.ok());
  // Canonical positions are the source's rotated to Y up.
  EXPECT_LT(MaxJointDistance(v, c->motion, a->to_y_up), 1e-9);
  // Canonical is Y up: the hips stay ~1 m above the floor plane y = 0.
  const GlobalPose p = ForwardKinematics(c->motion, 5);
  EXPECT_NEAR(p.positions[0].y(), 97, 10);
  auto back = FromCanonical(c->motion, c->layout);
  ASSERT_TRUE(back.ok());
  EXPECT_LT(MaxJointDistance(v, back.value()), 1e-9);
  // Floor coordinates: the source floor of a Z-up file is (x, y).
  const Eigen::Vector2d uv(3, 4);
  const Eigen::Vector2d xz = SourceFloorToCanonical(c->layout, uv);
  const Eigen::Vector3d src3(3, 4, 0), can3 = a->to_y_up * src3;
  EXPECT_NEAR(xz.x(), can3.x(), 1e-12);
  EXPECT_NEAR(xz.y(), can3.z(), 1e-12);
  EXPECT_LT((CanonicalFloorToSource(c->layout, xz) - uv).norm(), 1e-12);
  const double heading = 0.7;
  EXPECT_NEAR(CanonicalHeadingToSource(c->layout, SourceHeadingToCanonical(c->layout, heading)), heading, 1e-12);
}

TEST(BodyAnalysisTest, StandardLayoutIsTheIdentity) {
  const Motion m = Walk();
  auto a = AnalyzeBody({&m});
  ASSERT_TRUE(a.ok());
  auto c = ToCanonical(m, a.value());
  ASSERT_TRUE(c.ok());
  EXPECT_TRUE(c->layout.identity);
  ASSERT_NE(c->motion.skeleton().body(), nullptr);
  EXPECT_DOUBLE_EQ(c->motion.skeleton().CharacteristicLength(), a->body.body_length);
  for (int f = 0; f < m.num_frames(); f += 7)
    for (int j = 0; j < m.num_joints(); ++j) EXPECT_EQ(c->motion.rotation(f, j).coeffs(), m.rotation(f, j).coeffs());
}

TEST(BodyAnalysisTest, NothingMovingIsAnError) {
  Motion m(Walk().skeleton_ptr(), 1.0 / 30, 10);
  auto a = AnalyzeBody({&m});
  ASSERT_FALSE(a.ok());
  EXPECT_NE(a.error().message.find("no joint moves"), std::string::npos) << a.error().message;
}


// Units per metre on real clips, each clip alone, against the units the data README
// states: cmu/ and cmu_max/ in CMU units (1 unit = 0.0564 m, 17.73 units/m), cmu_daz/ in
// cm. Within 10 % for every clip, crouched or not (the legs do not change with the pose);
// clips of one skeleton give one figure.
TEST(BodyAnalysisTest, UnitsPerMetreOnRealClipsWithinTenPercent) {
  struct Set {
    const char* sub;
    double truth;
    int stride;
  } sets[] = {{"cmu", 1 / 0.0564, 5}, {"cmu_max", 1 / 0.0564, 1}, {"cmu_daz", 100, 2}};
  int checked = 0;
  for (const Set& set : sets) {
    const auto files = test::BvhFiles(set.sub);
    for (size_t i = 0; i < files.size(); i += static_cast<size_t>(set.stride)) {
      auto m = ReadBvhFile(files[i]);
      ASSERT_TRUE(m.ok()) << files[i] << ": " << m.error().message;
      auto a = AnalyzeBody({&m.value()});
      ASSERT_TRUE(a.ok()) << files[i] << ": " << a.error().message;
      EXPECT_EQ(a->units_reason, "legs") << files[i];
      EXPECT_NEAR(a->body.units_per_metre / set.truth, 1.0, 0.10) << files[i] << ": " << a->body.units_per_metre;
      ++checked;
    }
  }
  if (checked == 0) MOGRAPH_DATA_MISSING() << "no BVH data under " << test::DataDir() << " (set MOGRAPH_DATA)";
}

}  // namespace
}  // namespace mg::core
