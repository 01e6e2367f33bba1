// Distance picture: rendered pixels and the PNG decoded back with libpng.
#include "graph/distance_image.h"

#include <gtest/gtest.h>
#include <png.h>

#include <cmath>
#include <limits>
#include <memory>

#include "core/file_io.h"
#include "graph/motion_database.h"
#include "graph/motion_graph.h"
#include "test_data.h"

namespace mg::graph {
namespace {

using core::Channel;

std::shared_ptr<const MotionDatabase> Database(int clips, int frames) {
  std::vector<core::Joint> j(2);
  j[0].name = "Hips";
  j[0].channels = {Channel::kXposition, Channel::kYposition, Channel::kZposition,
                   Channel::kZrotation, Channel::kYrotation, Channel::kXrotation};
  j[1].name = "Leg";
  j[1].parent = 0;
  j[1].offset = {0, -10, 0};
  j[1].channels = {Channel::kZrotation, Channel::kYrotation, Channel::kXrotation};
  j[1].end_site = Eigen::Vector3d(0, -10, 2);
  auto sk = core::Skeleton::Create(std::move(j));
  EXPECT_TRUE(sk.ok());
  auto skp = std::make_shared<const core::Skeleton>(std::move(sk).value());
  auto db = std::make_shared<MotionDatabase>();
  db->skeleton = skp;
  for (int c = 0; c < clips; ++c) {
    core::Motion m(skp, 1.0 / 30, frames);
    for (int f = 0; f < frames; ++f) {
      m.translation(f, 0) = Eigen::Vector3d(0, 20, 1.0 * f);
      m.rotation(f, 1) = Eigen::Quaterniond(Eigen::AngleAxisd(0.4 * std::sin(0.3 * f + c), Eigen::Vector3d::UnitX()));
    }
    const std::string name = "c" + std::to_string(c);
    m.set_name(name);
    db->clips.push_back(std::move(m));
    db->sources.push_back({name, "", 0, 0, 30});
  }
  EXPECT_TRUE(db->Finalize().ok());
  return db;
}

Transition T(int from_clip, int from_frame, int to_clip, int to_frame) {
  Transition t;
  t.from_clip = from_clip;
  t.from_frame = from_frame;
  t.to_clip = to_clip;
  t.to_frame = to_frame;
  t.cost = 0.01f;
  return t;
}

struct Decoded {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;
  std::array<uint8_t, 3> at(int x, int y) const {
    const uint8_t* p = &rgb[(static_cast<size_t>(y) * width + x) * 3];
    return {p[0], p[1], p[2]};
  }
};

Decoded DecodePng(const std::string& bytes) {
  png_image img{};
  img.version = PNG_IMAGE_VERSION;
  Decoded d;
  if (!png_image_begin_read_from_memory(&img, bytes.data(), bytes.size())) {
    ADD_FAILURE() << "libpng: " << img.message;
    return d;
  }
  img.format = PNG_FORMAT_RGB;
  d.width = static_cast<int>(img.width);
  d.height = static_cast<int>(img.height);
  d.rgb.resize(PNG_IMAGE_SIZE(img));
  if (!png_image_finish_read(&img, nullptr, d.rgb.data(), 0, nullptr)) ADD_FAILURE() << "libpng: " << img.message;
  png_image_free(&img);
  return d;
}

// A full-resolution image (one pixel per frame) whose values grow with |a - b|, +inf
// where a window of k frames would cross a clip end.
DistanceImage Image(const MotionDatabase& db, int k) {
  DistanceImage im;
  const int n = db.num_frames();
  im.width = im.height = n;
  im.frames_per_pixel = 1;
  im.values.assign(static_cast<size_t>(n) * n, 0);
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b) {
      const int ca = db.ClipOfGlobalFrame(a), cb = db.ClipOfGlobalFrame(b);
      const bool defined = a + k <= db.clip_offset[ca + 1] && b + k <= db.clip_offset[cb + 1];
      im.values[static_cast<size_t>(a) * n + b] =
          defined ? 0.001f * std::abs(a - b) : std::numeric_limits<float>::infinity();
    }
  return im;
}

TEST(DistanceImageTest, ColourRampEnds) {
  EXPECT_EQ(DistanceColour(0), (std::array<uint8_t, 3>{253, 231, 37}));
  EXPECT_EQ(DistanceColour(1), (std::array<uint8_t, 3>{68, 1, 84}));
  EXPECT_EQ(DistanceColour(7), DistanceColour(1));
  EXPECT_EQ(DistanceColour(-1), DistanceColour(0));
  EXPECT_EQ(DistanceColour(std::nan("")), kUndefinedGrey);
  // Monotone in brightness (sum of channels) from similar to dissimilar.
  int prev = 1000;
  for (int q = 0; q <= 20; ++q) {
    const auto c = DistanceColour(q / 20.0);
    const int sum = c[0] + c[1] + c[2];
    EXPECT_LE(sum, prev + 1) << q;
    prev = sum;
  }
}

TEST(DistanceImageTest, PngHasSizeTransitionDotsBoundariesAndGrey) {
  auto db = Database(2, 40);
  const int k = 5;
  GraphAssemblyOptions opt;
  opt.window_frames = k;
  auto g = MotionGraph::Build(db, {T(0, 20, 1, 9), T(1, 30, 0, 14)}, opt);
  ASSERT_TRUE(g.ok()) << g.error().message;
  const DistanceImage im = Image(*db, k);
  DistancePngOptions o;
  o.dot_radius = 1;
  auto png = EncodeDistancePng(im, g.value().get(), *db, o);
  ASSERT_TRUE(png.ok()) << png.error().message;
  EXPECT_EQ(png->substr(1, 3), "PNG");
  const Decoded d = DecodePng(png.value());
  ASSERT_EQ(d.width, 80);
  ASSERT_EQ(d.height, 80);
  // Transition A_i -> B_j at row global(i), column global(j) - k + 1, with its 3x3 square.
  for (const Transition& t : g.value()->transitions()) {
    const int y = db->clip_offset[t.from_clip] + t.from_frame;
    const int x = db->clip_offset[t.to_clip] + t.to_frame - k + 1;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) EXPECT_EQ(d.at(x + dx, y + dy), kTransitionColour) << x << "," << y;
  }
  EXPECT_NE(d.at(45 + 2, 20), kTransitionColour);  // just outside the square of A_20 -> B_9
  // Clip boundary at global frame 40: a white row and column.
  for (int q = 0; q < 80; q += 7) {
    EXPECT_EQ(d.at(40, q), kBoundaryColour) << q;
    EXPECT_EQ(d.at(q, 40), kBoundaryColour) << q;
  }
  // Undefined window (crosses the end of clip 0) is grey; the diagonal is the bright end.
  EXPECT_EQ(d.at(10, 38), kUndefinedGrey);
  EXPECT_EQ(d.at(5, 5), DistanceColour(0));
  // Larger distances are darker.
  const auto near = d.at(12, 10), far = d.at(30, 2);
  EXPECT_GT(near[0] + near[1] + near[2], far[0] + far[1] + far[2]);
}

TEST(DistanceImageTest, DownsampledImageMapsFramesToPixels) {
  auto db = Database(3, 40);  // 120 frames into 30 pixels: 4 frames per pixel
  const int k = 5;
  GraphAssemblyOptions opt;
  opt.window_frames = k;
  auto g = MotionGraph::Build(db, {T(0, 20, 2, 9), T(2, 30, 0, 14)}, opt);
  ASSERT_TRUE(g.ok()) << g.error().message;
  DistanceImage im;
  im.width = im.height = 30;
  im.frames_per_pixel = 4;
  im.values.assign(900, 0.5f);
  DistancePngOptions o;
  o.dot_radius = 0;
  o.scale_max = 1;
  auto rgb = RenderDistanceRgb(im, g.value().get(), *db, o);
  ASSERT_TRUE(rgb.ok()) << rgb.error().message;
  auto px = [&](int x, int y) {
    const uint8_t* p = &rgb.value()[(static_cast<size_t>(y) * 30 + x) * 3];
    return std::array<uint8_t, 3>{p[0], p[1], p[2]};
  };
  // A_20 -> C_9: row 20 / 4 = 5, column (80 + 9 - 4) / 4 = 21.
  EXPECT_EQ(px(21, 5), kTransitionColour);
  EXPECT_EQ(px(18, 5), DistanceColour(0.5));
  EXPECT_EQ(px(10, 3), kBoundaryColour);  // clip 1 starts at frame 40 -> pixel 10
  EXPECT_EQ(px(3, 20), kBoundaryColour);  // clip 2 at frame 80 -> pixel 20
}

TEST(DistanceImageTest, WritesFileAtomically) {
  auto db = Database(2, 40);
  const DistanceImage im = Image(*db, 5);
  const auto path = test::TempDir() / "distance.png";
  ASSERT_TRUE(WriteDistancePng(im, nullptr, *db, path).ok());
  auto bytes = core::ReadFileToString(path);
  ASSERT_TRUE(bytes.ok());
  const Decoded d = DecodePng(bytes.value());
  EXPECT_EQ(d.width, 80);
  EXPECT_EQ(d.height, 80);
}

TEST(DistanceImageTest, RejectsBadImages) {
  auto db = Database(1, 40);
  DistanceImage empty;
  auto r = EncodeDistancePng(empty, nullptr, *db);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(r.error().message.find("empty"), std::string::npos);
  DistanceImage wrong;
  wrong.width = 4;
  wrong.height = 4;
  wrong.values.assign(15, 0);
  r = EncodeDistancePng(wrong, nullptr, *db);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("expected 16 values, got 15"), std::string::npos) << r.error().message;
}

}  // namespace
}  // namespace mg::graph
