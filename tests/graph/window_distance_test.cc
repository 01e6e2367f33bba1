#include "graph/window_distance.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "core/rotation.h"
#include "graph/build_stages.h"
#include "test_data.h"

namespace mg::graph {
namespace {

// The Database stage on clips already at the working rate (30 fps).
Result<MotionDatabase> DatabaseOf(std::vector<core::Motion> clips) {
  auto db = DatabaseStage(ClipSet{std::move(clips), {}}, BuildParams{});
  if (!db.ok()) return db.error();
  return std::move(*db.value());
}

// Moves a clip rigidly on the floor by editing its root (joint 0, which carries the
// position channels in cmu/) translation and rotation directly.
core::Motion MoveOnFloor(const core::Motion& m, const core::FloorTransform& t) {
  core::Motion out = m;
  const int slot = m.skeleton().translation_slot(0);
  for (int f = 0; f < m.num_frames(); ++f) {
    const Eigen::Vector3d p = m.translation(f, slot);
    const double c = std::cos(t.theta), s = std::sin(t.theta);
    out.translation(f, slot) = Eigen::Vector3d(c * p.x() + s * p.z() + t.tx, p.y(), -s * p.x() + c * p.z() + t.tz);
    out.rotation(f, 0) = (core::YawRotation(t.theta) * m.rotation(f, 0)).normalized();
  }
  return out;
}

class WindowDistanceTest : public ::testing::Test {
 protected:
  static constexpr int kK = 10;
  static void SetUpTestSuite() {
    if (!std::filesystem::is_directory(test::DataDir() / "cmu")) return;  // SetUp says so
    const auto dir = test::DataDir() / "cmu";
    // 09_12 walks forward, back, sideways.
    auto loaded = DatabaseFromFiles({dir / "07_01.bvh", dir / "09_12.bvh"}, BuildParams{});
    ASSERT_TRUE(loaded.ok()) << loaded.error().message;
    const MotionDatabase& both = *loaded.value();
    ASSERT_GE(both.FindClip("09_12"), 1);
    std::vector<core::Motion> clips = {both.clips[0], both.clips[both.FindClip("09_12")]};
    // Clip 2: a copy of clip 0 moved on the floor (quadrant 3 angle, far away).
    clips.push_back(MoveOnFloor(clips[0], moved_));
    clips.back().set_name("moved");
    auto db = DatabaseOf(std::move(clips));
    ASSERT_TRUE(db.ok()) << db.error().message;
    db_ = new MotionDatabase(std::move(db.value()));
    auto cloud = BuildPoseCloud(*db_);
    ASSERT_TRUE(cloud.ok());
    cloud_ = new PoseCloud(std::move(cloud.value()));
  }
  static void TearDownTestSuite() {
    delete cloud_;
    delete db_;
  }
  static int Global(int clip, int frame) { return db_->clip_offset[clip] + frame; }
  static inline const core::FloorTransform moved_{-2.4, 310.0, -145.0};
  void SetUp() override {
    if (!db_) MOGRAPH_DATA_MISSING() << "cmu/ not found under " << test::DataDir();
  }
  static MotionDatabase* db_;
  static PoseCloud* cloud_;
};
MotionDatabase* WindowDistanceTest::db_ = nullptr;
PoseCloud* WindowDistanceTest::cloud_ = nullptr;

TEST_F(WindowDistanceTest, ZeroForIdenticalWindows) {
  for (int a : {0, 17, Global(1, 300)}) {
    auto r = ReferenceWindowDistance(*cloud_, a, a, kK);
    ASSERT_TRUE(r.ok());
    EXPECT_NEAR(r->distance_sq, 0.0, 1e-18);
    EXPECT_NEAR(r->align.theta, 0.0, 1e-12);
    EXPECT_NEAR(r->align.tx, 0.0, 1e-9);
    EXPECT_NEAR(r->align.tz, 0.0, 1e-9);
  }
}

TEST_F(WindowDistanceTest, InvariantToMovingOneClipAndAlignUndoesTheMove) {
  const int n0 = db_->clips[0].num_frames();
  // The moved copy matches its original exactly, and align = inverse of the move.
  for (int f : {0, n0 / 2, n0 - kK}) {
    auto r = ReferenceWindowDistance(*cloud_, Global(0, f), Global(2, f), kK);
    ASSERT_TRUE(r.ok());
    EXPECT_LT(r->cost, 1e-9);
    const core::FloorTransform inv = core::Inverse(moved_);
    EXPECT_NEAR(core::WrapAngle(r->align.theta - inv.theta), 0.0, 1e-9);
    EXPECT_NEAR(r->align.tx, inv.tx, 1e-6);
    EXPECT_NEAR(r->align.tz, inv.tz, 1e-6);
  }
  // Against a third clip: same distance whichever copy is used, and the alignments
  // differ exactly by the move.
  std::mt19937 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    const int f = std::uniform_int_distribution<int>(0, n0 - kK)(rng);
    const int g = std::uniform_int_distribution<int>(0, db_->clips[1].num_frames() - kK)(rng);
    auto orig = ReferenceWindowDistance(*cloud_, Global(1, g), Global(0, f), kK);
    auto move = ReferenceWindowDistance(*cloud_, Global(1, g), Global(2, f), kK);
    ASSERT_TRUE(orig.ok() && move.ok());
    EXPECT_NEAR(move->distance_sq, orig->distance_sq, 1e-9 * (1 + orig->distance_sq));
    EXPECT_GT(orig->cost, 1e-3);  // genuinely different windows
    // align_move o moved == align_orig (maps clip 0 coordinates onto clip 1).
    const core::FloorTransform composed = core::Compose(move->align, moved_);
    EXPECT_NEAR(core::WrapAngle(composed.theta - orig->align.theta), 0.0, 1e-9);
    EXPECT_NEAR(composed.tx, orig->align.tx, 1e-6);
    EXPECT_NEAR(composed.tz, orig->align.tz, 1e-6);
  }
}

TEST_F(WindowDistanceTest, AllFourQuadrantsOfTheAngle) {
  // A window against rotated copies of itself: the recovered angle is the inverse
  // rotation whichever quadrant it lies in (atan would fold two of them).
  for (double theta : {0.3, 1.9, -1.9, -0.3, 3.1, -3.1}) {
    std::vector<core::Motion> clips = {db_->clips[1], MoveOnFloor(db_->clips[1], {theta, 5.0, -3.0})};
    auto db = DatabaseOf(std::move(clips));
    ASSERT_TRUE(db.ok());
    auto cloud = BuildPoseCloud(*db);
    ASSERT_TRUE(cloud.ok());
    auto r = ReferenceWindowDistance(*cloud, 120, db->clip_offset[1] + 120, kK);
    ASSERT_TRUE(r.ok());
    EXPECT_NEAR(core::WrapAngle(r->align.theta + theta), 0.0, 1e-9) << theta;
    EXPECT_LT(r->cost, 1e-9);
  }
}

TEST_F(WindowDistanceTest, ResidualEqualsClosedFormAndIsSymmetric) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 50; ++trial) {
    std::uniform_int_distribution<int> any(0, cloud_->num_frames - 1);
    int a = any(rng), b = any(rng);
    if (!cloud_->WindowInside(a, kK) || !cloud_->WindowInside(b, kK)) continue;
    auto r = ReferenceWindowDistance(*cloud_, a, b, kK);
    auto cf = ClosedFormWindowDistance(*cloud_, a, b, kK);
    auto back = ReferenceWindowDistance(*cloud_, b, a, kK);
    ASSERT_TRUE(r.ok() && cf.ok() && back.ok());
    EXPECT_NEAR(r->distance_sq, *cf, 1e-9 * (1 + *cf));
    EXPECT_NEAR(back->distance_sq, r->distance_sq, 1e-9 * (1 + *cf));
    // The reverse alignment is the inverse.
    const core::FloorTransform id = core::Compose(r->align, back->align);
    EXPECT_NEAR(core::WrapAngle(id.theta), 0.0, 1e-9);
    EXPECT_NEAR(id.tx, 0.0, 1e-6);
    EXPECT_NEAR(id.tz, 0.0, 1e-6);
    // Optimal: perturbing the alignment never lowers the residual.
    for (double dt : {-0.02, 0.02}) {
      const double c = std::cos(r->align.theta + dt), s = std::sin(r->align.theta + dt);
      double sum = 0;
      for (int t = 0; t < kK; ++t)
        for (int p = 0; p < cloud_->num_points(); ++p) {
          const double* pa = cloud_->point(a + t, p);
          const double* pb = cloud_->point(b + t, p);
          const double x = c * pb[0] + s * pb[2] + r->align.tx, z = -s * pb[0] + c * pb[2] + r->align.tz;
          sum += cloud_->points.weight[p] / kK *
                 ((pa[0] - x) * (pa[0] - x) + (pa[1] - pb[1]) * (pa[1] - pb[1]) + (pa[2] - z) * (pa[2] - z));
        }
      EXPECT_GE(sum, r->distance_sq - 1e-9);
    }
  }
}

// The residual applies the alignment with its cos and sin taken once per window pair:
// bit for bit the sum of core::Apply per point (w_p / k, then the squared norm).
TEST_F(WindowDistanceTest, ResidualIsTheSumOfCoreApplyBitForBit) {
  std::mt19937 rng(12);
  std::uniform_int_distribution<int> any(0, cloud_->num_frames - 1);
  int checked = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const int a = any(rng), b = any(rng);
    if (!cloud_->WindowInside(a, kK) || !cloud_->WindowInside(b, kK)) continue;
    auto r = ReferenceWindowDistance(*cloud_, a, b, kK);
    ASSERT_TRUE(r.ok());
    double sum = 0;
    for (int t = 0; t < kK; ++t)
      for (int p = 0; p < cloud_->num_points(); ++p) {
        const double* pa = cloud_->point(a + t, p);
        const double* pb = cloud_->point(b + t, p);
        const Eigen::Vector3d q = core::Apply(r->align, Eigen::Vector3d(pb[0], pb[1], pb[2]));
        sum += cloud_->points.weight[p] / kK * (Eigen::Vector3d(pa[0], pa[1], pa[2]) - q).squaredNorm();
      }
    ASSERT_EQ(std::memcmp(&sum, &r->distance_sq, sizeof(double)), 0) << "pair " << a << ", " << b;
    ++checked;
  }
  EXPECT_GT(checked, 100);
}

TEST_F(WindowDistanceTest, RejectsWindowsCrossingAClipBoundary) {
  const int last = db_->clip_offset[1] - 1;
  auto r = ReferenceWindowDistance(*cloud_, last - 2, 0, kK);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(r.error().message.find("does not lie inside one clip"), std::string::npos);
  EXPECT_FALSE(ReferenceWindowDistance(*cloud_, 0, 0, 0).ok());
  EXPECT_FALSE(ReferenceWindowDistance(*cloud_, 0, cloud_->num_frames, kK).ok());
}

}  // namespace
}  // namespace mg::graph
