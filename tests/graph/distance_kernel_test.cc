#include "graph/distance_kernel.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>

#include "graph/build_stages.h"
#include "graph/window_distance.h"
#include "test_data.h"

namespace mg::graph {
namespace {

// Tolerance of the float kernel against the double reference, on the relative cost
// sqrt(D) / L: |cost_fast - cost_ref| <= kRel * cost_ref + kAbs. The absolute part
// covers near-zero distances, where D is a difference of second moments ~1e5 times
// larger and float rounding (~1e-7 of them) dominates; sqrt turns that into ~3e-4.
constexpr double kRel = 2e-4;
constexpr double kAbs = 3e-4;

class DistanceKernelTest : public ::testing::Test {
 protected:
  static constexpr int kK = 10;
  static void SetUpTestSuite() {
    if (!std::filesystem::is_directory(test::DataDir() / "cmu")) return;  // SetUp says so
    const auto dir = test::DataDir() / "cmu";
    // Long wandering clips (uneven terrain 38 s, jumps and turns, walking in all
    // directions) next to short straight walks and a run: far from the origin.
    auto db = DatabaseFromFiles(
        {dir / "03_03.bvh", dir / "01_01.bvh", dir / "09_12.bvh", dir / "07_01.bvh", dir / "09_01.bvh"}, BuildParams{});
    ASSERT_TRUE(db.ok()) << db.error().message;
    db_ = new MotionDatabase(std::move(*db.value()));
    auto cloud = BuildPoseCloud(*db_);
    ASSERT_TRUE(cloud.ok());
    cloud_ = new PoseCloud(std::move(cloud.value()));
    auto kernel = DistanceKernel::Create(*cloud_, kK);
    ASSERT_TRUE(kernel.ok());
    kernel_ = new DistanceKernel(std::move(kernel.value()));
  }
  static void TearDownTestSuite() {
    delete kernel_;
    delete cloud_;
    delete db_;
  }
  static double Cost(float d) { return std::sqrt(static_cast<double>(d)); }  // D is in body lengths^2
  void SetUp() override {
    if (!db_) MOGRAPH_DATA_MISSING() << "cmu/ not found under " << test::DataDir();
  }
  static MotionDatabase* db_;
  static PoseCloud* cloud_;
  static DistanceKernel* kernel_;
};
MotionDatabase* DistanceKernelTest::db_ = nullptr;
PoseCloud* DistanceKernelTest::cloud_ = nullptr;
DistanceKernel* DistanceKernelTest::kernel_ = nullptr;

TEST_F(DistanceKernelTest, TheDataWandersFarFromTheOrigin) {
  // Otherwise the precision tests below would prove little.
  double far = 0;
  for (int f = 0; f < cloud_->num_frames; ++f) {
    const double* p = cloud_->point(f, 0);
    far = std::max(far, std::hypot(p[0], p[2]));
  }
  EXPECT_GT(far, 1.5 * cloud_->characteristic_length);  // metres away
  EXPECT_GT(cloud_->num_frames, 2000);
}

TEST_F(DistanceKernelTest, RandomPairsMatchTheReference) {
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> any(0, cloud_->num_frames - 1);
  double worst_rel = 0, worst_abs = 0;
  int checked = 0;
  DistanceKernel::Workspace ws;
  while (checked < 3000) {
    const int a = any(rng), b = any(rng);
    if (!kernel_->valid(a) || !kernel_->valid(b)) {
      EXPECT_TRUE(std::isinf(kernel_->PairDistance(a, b)));
      continue;
    }
    auto ref = ReferenceWindowDistance(*cloud_, a, b, kK);
    ASSERT_TRUE(ref.ok());
    float block = 0;
    kernel_->ComputeBlock(a, a + 1, b, b + 1, &block, 1, &ws);
    for (float d : {kernel_->PairDistance(a, b), block}) {
      const double err = std::abs(Cost(d) - ref->cost);
      EXPECT_LE(err, kRel * ref->cost + kAbs) << a << " " << b << " ref " << ref->cost;
      if (ref->cost > 0.01) worst_rel = std::max(worst_rel, err / ref->cost);
      worst_abs = std::max(worst_abs, err);
    }
    ++checked;
  }
  std::printf("[ info ] random pairs: max relative cost error %.3g (cost > 0.01), max absolute %.3g\n", worst_rel,
              worst_abs);
}

TEST_F(DistanceKernelTest, FullTileMatchesTheReference) {
  // One tile of 40 rows against every column (crossing all clip boundaries).
  const int n = cloud_->num_frames;
  const int r0 = db_->clip_offset[2] - 25;  // straddles the end of clip 1
  const int rows = 40;
  std::vector<float> out(static_cast<size_t>(rows) * n);
  DistanceKernel::Workspace ws;
  kernel_->ComputeBlock(r0, r0 + rows, 0, n, out.data(), n, &ws);
  double worst_rel = 0;
  long long finite = 0;
  for (int i = 0; i < rows; ++i)
    for (int b = 0; b < n; ++b) {
      const float d = out[static_cast<size_t>(i) * n + b];
      const int a = r0 + i;
      if (!cloud_->WindowInside(a, kK) || !cloud_->WindowInside(b, kK)) {
        EXPECT_TRUE(std::isinf(d)) << a << " " << b;
        continue;
      }
      ++finite;
      auto ref = ReferenceWindowDistance(*cloud_, a, b, kK);
      ASSERT_TRUE(ref.ok());
      const double err = std::abs(Cost(d) - ref->cost);
      ASSERT_LE(err, kRel * ref->cost + kAbs) << a << " " << b << " ref " << ref->cost;
      if (ref->cost > 0.01) worst_rel = std::max(worst_rel, err / ref->cost);
    }
  EXPECT_GT(finite, rows * n / 2);
  std::printf("[ info ] full tile %d x %d: max relative cost error %.3g (cost > 0.01)\n", rows, n, worst_rel);
}

TEST_F(DistanceKernelTest, BlocksAgreeWithEachOtherAndWithPairs) {
  // A block computed whole equals the same entries computed in pieces (tiling and
  // column blocking do not change the maths), and the diagonal is ~0.
  const int r0 = 200, rows = 70, c0 = 100, cols = DistanceKernel::kColumnBlock + 300;
  std::vector<float> whole(static_cast<size_t>(rows) * cols), piece(static_cast<size_t>(rows) * cols);
  DistanceKernel::Workspace ws;
  kernel_->ComputeBlock(r0, r0 + rows, c0, c0 + cols, whole.data(), cols, &ws);
  for (int i0 = 0; i0 < rows; i0 += 17)
    for (int j0 = 0; j0 < cols; j0 += 301) {
      const int i1 = std::min(rows, i0 + 17), j1 = std::min(cols, j0 + 301);
      kernel_->ComputeBlock(r0 + i0, r0 + i1, c0 + j0, c0 + j1, piece.data() + static_cast<size_t>(i0) * cols + j0,
                            cols, &ws);
    }
  for (size_t e = 0; e < whole.size(); ++e) {
    const int a = r0 + static_cast<int>(e) / cols, b = c0 + static_cast<int>(e) % cols;
    if (std::isinf(whole[e])) {
      EXPECT_TRUE(std::isinf(piece[e]));
      continue;
    }
    EXPECT_NEAR(Cost(piece[e]), Cost(whole[e]), kAbs) << a << " " << b;
    EXPECT_NEAR(Cost(kernel_->PairDistance(a, b)), Cost(whole[e]), kAbs) << a << " " << b;
    if (a == b) {
      EXPECT_LT(Cost(whole[e]), kAbs);
    }
  }
}

// The run-time chosen AVX2 path performs Eigen's operations entry by entry, so it
// gives Eigen's floats bit for bit: on real data, for blocks of every shape the
// finder asks for (128-row tiles with their halo, partial last tiles and column
// blocks, a few rows or columns, rows and columns at every remainder of Eigen's
// micro-kernels) and outputs at every alignment (Eigen's sqrt differs between its
// packets and its scalar head and tail). Where the CPU lacks AVX2 it says so.
// ComputeBlock on `path` gives the Eigen path's floats bit for bit (memcmp).
void ExpectEigensBits(const DistanceKernel& kernel, const MotionDatabase& db, const PoseCloud& cloud,
                      DistanceBlockPath path) {
  const int n = cloud.num_frames;
  struct Shape {
    int r0, rows, c0, cols, pad;
  };
  std::vector<Shape> shapes = {{999, 130, 1000, n - 1000, 0},   // a finder tile: 128 rows + halo, to the end
                               {n - 70, 70, n - 69, 69, 1},     // the last tile
                               {10, 2, 5, 3, 3},                // tiny: Eigen's coefficient-wise products
                               {300, 1, 0, 700, 2},             // one row
                               {db.clip_offset[1] - 12, 30, db.clip_offset[1] - 40, 600, 1}};  // clip ends
  for (int rows = 2; rows <= 13; ++rows)
    for (int cols : {5, 8, 9, 13, 16, 17, 24, 28, 31, 33, 47, 515, 521, 530})
      for (int c0 : {700, 704})  // 704: PackColumns' panels (a multiple of 16)
        shapes.push_back({400 + rows, rows, c0, cols, rows % 4});
  shapes.push_back({999, 130, 1024, n - 1024, 0});  // a finder tile, columns from a multiple of 16
  shapes.push_back({n - 130, 130, n - 128, 128, 0});
  DistanceKernel::Workspace ws_eigen, ws_avx2;
  long long finite = 0;
  for (const Shape& sh : shapes) {
    const std::ptrdiff_t stride = sh.cols + sh.pad;
    std::vector<float> eigen(static_cast<size_t>(sh.rows) * stride + 4, -1.0f), avx2 = eigen;
    for (int offset = 0; offset < 4; ++offset) {  // every alignment of the output within 16 bytes
      kernel.ComputeBlock(sh.r0, sh.r0 + sh.rows, sh.c0, sh.c0 + sh.cols, eigen.data() + offset, stride, &ws_eigen,
                          DistanceBlockPath::kEigen);
      kernel.ComputeBlock(sh.r0, sh.r0 + sh.rows, sh.c0, sh.c0 + sh.cols, avx2.data() + offset, stride, &ws_avx2, path);
      ASSERT_EQ(std::memcmp(eigen.data(), avx2.data(), eigen.size() * sizeof(float)), 0)
          << "block rows " << sh.r0 << "+" << sh.rows << " cols " << sh.c0 << "+" << sh.cols << " offset " << offset;
      for (float v : eigen) finite += std::isfinite(v) && v != -1.0f;
    }
  }
  EXPECT_GT(finite, 1000000);
}

TEST_F(DistanceKernelTest, Avx2PathGivesEigensBitsExactly) {
  if (!DistanceKernel::Supported(DistanceBlockPath::kAvx2)) GTEST_SKIP() << "no AVX2 path on this build or CPU";
  if (!DistanceKernel::Supported(DistanceBlockPath::kAvx512)) {
    EXPECT_EQ(DistanceKernel::AutoPath(), DistanceBlockPath::kAvx2);
  }
  ExpectEigensBits(*kernel_, *db_, *cloud_, DistanceBlockPath::kAvx2);
}

TEST_F(DistanceKernelTest, Avx512PathGivesEigensBitsExactly) {
  if (!DistanceKernel::Supported(DistanceBlockPath::kAvx512)) GTEST_SKIP() << "no AVX-512 path on this build or CPU";
  EXPECT_EQ(DistanceKernel::AutoPath(), DistanceBlockPath::kAvx512);
  ExpectEigensBits(*kernel_, *db_, *cloud_, DistanceBlockPath::kAvx512);
  // With the columns packed once (as the finder does): the same bits again.
  DistanceKernel packed = *kernel_;
  packed.PackColumns(3);
  ExpectEigensBits(packed, *db_, *cloud_, DistanceBlockPath::kAvx512);
}

TEST_F(DistanceKernelTest, InvalidWindowsAreInfinite) {
  const int end0 = db_->clip_offset[1];
  for (int a = end0 - kK + 1; a < end0; ++a) EXPECT_FALSE(kernel_->valid(a));
  EXPECT_TRUE(kernel_->valid(end0 - kK));
  EXPECT_TRUE(kernel_->valid(end0));
  float row[5];
  DistanceKernel::Workspace ws;
  kernel_->ComputeBlock(end0 - 3, end0 - 2, 0, 5, row, 5, &ws);
  for (float v : row) EXPECT_TRUE(std::isinf(v));
  EXPECT_FALSE(DistanceKernel::Create(*cloud_, 0).ok());
}

}  // namespace
}  // namespace mg::graph
