#include "graph/pose_cloud.h"

#include <gtest/gtest.h>

#include <numeric>

#include "core/kinematics.h"
#include "graph/build_stages.h"
#include "test_data.h"

namespace mg::graph {
namespace {

class PoseCloudTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!std::filesystem::is_directory(test::DataDir() / "cmu")) return;  // SetUp says so
    const auto dir = test::DataDir() / "cmu";
    auto db = DatabaseFromFiles({dir / "07_01.bvh", dir / "07_02.bvh"}, BuildParams{});
    ASSERT_TRUE(db.ok()) << db.error().message;
    db_ = new MotionDatabase(std::move(*db.value()));
  }
  static void TearDownTestSuite() {
    delete db_;
    db_ = nullptr;
  }
  void SetUp() override {
    if (!db_) MOGRAPH_DATA_MISSING() << "cmu/ not found under " << test::DataDir();
  }
  static MotionDatabase* db_;
};
MotionDatabase* PoseCloudTest::db_ = nullptr;

TEST_F(PoseCloudTest, SkipsPointsThatAlwaysCoincideWithTheirParent) {
  const core::Skeleton& sk = *db_->skeleton;
  const PointSet with = SelectPoints(sk);
  PoseCloudOptions no_sites;
  no_sites.include_end_sites = false;
  const PointSet without = SelectPoints(sk, no_sites);
  int zero_offset = 0, sites = 0;
  for (int j = 1; j < sk.num_joints(); ++j) {
    if (sk.translation_slot(j) < 0 && sk.joint(j).offset.norm() < 1e-9) ++zero_offset;
    if (sk.joint(j).end_site && sk.joint(j).end_site->norm() > 1e-9) ++sites;
  }
  EXPECT_EQ(zero_offset, 10);  // README: 10 non-root joints with OFFSET 0 0 0
  EXPECT_EQ(without.size(), sk.num_joints() - zero_offset);
  EXPECT_EQ(with.size(), without.size() + sites);
  for (int p = 0; p < with.size(); ++p) {
    const int j = with.joint[p];
    if (!with.end_site[p] && j > 0) {
      EXPECT_GT(sk.joint(j).offset.norm(), 1e-9) << sk.joint(j).name;
    }
  }
  EXPECT_NEAR(std::accumulate(with.weight.begin(), with.weight.end(), 0.0), 1.0, 1e-12);
  // The thigh carries more weight than a finger joint.
  double knee = 0, finger = 0;
  for (int p = 0; p < with.size(); ++p) {
    if (with.end_site[p]) continue;
    if (sk.joint(with.joint[p]).name == "LeftLeg") knee = with.weight[p];
    if (sk.joint(with.joint[p]).name == "LeftHandIndex1") finger = with.weight[p];
  }
  EXPECT_GT(knee, 3 * finger);
  EXPECT_GT(finger, 0.0);
}

TEST(PoseCloud, WeightsAreHalfBoneLengthsAtEachEnd) {
  // root -(2)- a -(0)- b -(1)- c -(3)- End Site.  b coincides with a and is dropped;
  // the bone a..c has length 1.
  std::vector<core::Joint> joints(4);
  // Names assigned as strings: GCC 12 -O3 reports a false -Wrestrict on char-literal
  // assignment here.
  joints[0].name = std::string("root");
  joints[0].channels = {core::Channel::kXposition, core::Channel::kYposition, core::Channel::kZposition};
  joints[1].name = std::string("a");
  joints[1].parent = 0;
  joints[1].offset = {0, 2, 0};
  joints[2].name = std::string("b");
  joints[2].parent = 1;
  joints[3].name = std::string("c");
  joints[3].parent = 2;
  joints[3].offset = {1, 0, 0};
  joints[3].end_site = Eigen::Vector3d(0, 0, 3);
  auto sk = core::Skeleton::Create(joints);
  ASSERT_TRUE(sk.ok()) << sk.error().message;
  const PointSet set = SelectPoints(*sk);
  ASSERT_EQ(set.size(), 4);
  EXPECT_EQ(set.joint, (std::vector<int>{0, 1, 3, 3}));
  EXPECT_EQ(set.end_site, (std::vector<uint8_t>{0, 0, 0, 1}));
  const std::vector<double> expect = {1 / 6.0, 1.5 / 6.0, 2 / 6.0, 1.5 / 6.0};
  for (int p = 0; p < 4; ++p) EXPECT_NEAR(set.weight[p], expect[p], 1e-12) << p;
  PoseCloudOptions no_sites;
  no_sites.include_end_sites = false;
  const PointSet joints_only = SelectPoints(*sk, no_sites);
  ASSERT_EQ(joints_only.size(), 3);
  EXPECT_NEAR(joints_only.weight[2], 0.5 / 3.0, 1e-12);
}

TEST_F(PoseCloudTest, PointsAreForwardKinematicsOfEveryClipFrame) {
  auto cloud = BuildPoseCloud(*db_);
  ASSERT_TRUE(cloud.ok()) << cloud.error().message;
  EXPECT_EQ(cloud->num_frames, db_->num_frames());
  EXPECT_EQ(cloud->num_clips(), db_->num_clips());
  EXPECT_DOUBLE_EQ(cloud->characteristic_length, db_->skeleton->CharacteristicLength());
  for (int c = 0; c < db_->num_clips(); ++c)
    for (int f : {0, db_->clips[c].num_frames() / 2, db_->clips[c].num_frames() - 1}) {
      const int g = db_->clip_offset[c] + f;
      EXPECT_EQ(cloud->frame_clip[g], c);
      const core::GlobalPose pose = core::ForwardKinematics(db_->clips[c], f);
      for (int p = 0; p < cloud->num_points(); ++p) {
        const int j = cloud->points.joint[p];
        const Eigen::Vector3d expect =
            cloud->points.end_site[p] ? core::EndSitePosition(*db_->skeleton, j, pose) : pose.positions[j];
        const double* got = cloud->point(g, p);
        EXPECT_NEAR((Eigen::Vector3d(got[0], got[1], got[2]) - expect).norm(), 0.0, 1e-9);
      }
    }
  // Windows never cross a clip boundary.
  const int k = 10;
  const int last_of_clip0 = db_->clip_offset[1] - 1;
  EXPECT_TRUE(cloud->WindowInside(last_of_clip0 - k + 1, k));
  EXPECT_FALSE(cloud->WindowInside(last_of_clip0 - k + 2, k));
  EXPECT_TRUE(cloud->WindowInside(last_of_clip0 + 1, k));
  EXPECT_FALSE(cloud->WindowInside(-1, k));
  EXPECT_FALSE(cloud->WindowInside(cloud->num_frames - k + 1, k));
}

TEST(PoseCloud, RejectsUnfinalizedDatabase) {
  MotionDatabase empty;
  auto r = BuildPoseCloud(empty);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
}

}  // namespace
}  // namespace mg::graph
