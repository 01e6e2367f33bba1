#include "graph/pose_cloud.h"

#include <gtest/gtest.h>

#include <numeric>

#include "core/kinematics.h"
#include "graph/clip_loader.h"
#include "test_data.h"

namespace mg::graph {
namespace {

class PoseCloudTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const auto dir = test::DataDir() / "cmu";
    test::LoadOptions opt;
    opt.drop_first_frame = true;
    auto db = test::LoadDatabase({dir / "07_01.bvh", dir / "07_02.bvh"}, opt);
    ASSERT_TRUE(db.ok()) << db.error().message;
    db_ = new MotionDatabase(std::move(db.value()));
  }
  static void TearDownTestSuite() {
    delete db_;
    db_ = nullptr;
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
  EXPECT_DOUBLE_EQ(with.weight.front(), with.weight.back());  // uniform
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
