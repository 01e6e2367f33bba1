#include "graph/distance_image.h"

#include <png.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/file_io.h"
#include "graph/motion_database.h"
#include "graph/motion_graph.h"

namespace mg::graph {
namespace {

// Viridis sampled at 9 points (matplotlib's values, rounded), from dark to bright.
constexpr std::array<std::array<uint8_t, 3>, 9> kViridis{{{68, 1, 84},
                                                          {71, 44, 122},
                                                          {59, 82, 139},
                                                          {44, 114, 142},
                                                          {33, 145, 140},
                                                          {39, 173, 129},
                                                          {94, 201, 98},
                                                          {170, 220, 50},
                                                          {253, 231, 37}}};

double AutoScale(const std::vector<float>& values) {
  std::vector<float> finite;
  finite.reserve(values.size());
  for (float v : values)
    if (std::isfinite(v)) finite.push_back(v);
  if (finite.empty()) return 1;
  const size_t k = std::min(finite.size() - 1, static_cast<size_t>(0.95 * static_cast<double>(finite.size())));
  std::nth_element(finite.begin(), finite.begin() + static_cast<long>(k), finite.end());
  const double s = finite[k];
  return s > 0 ? s : 1;
}

// Boundary lines closer than this to the previous one are skipped, so runs of tiny
// clips in a down-sampled picture do not paint over the distances.
constexpr int kMinBoundarySpacing = 3;

}  // namespace

std::array<uint8_t, 3> DistanceColour(double t) {
  if (std::isnan(t)) return kUndefinedGrey;
  t = std::clamp(t, 0.0, 1.0);
  // Reversed ramp: t = 0 (similar) is the bright end.
  const double u = (1 - t) * (kViridis.size() - 1);
  const int a = std::min(static_cast<int>(u), static_cast<int>(kViridis.size()) - 2);
  const double f = u - a;
  std::array<uint8_t, 3> c{};
  for (int ch = 0; ch < 3; ++ch)
    c[ch] = static_cast<uint8_t>(std::lround((1 - f) * kViridis[a][ch] + f * kViridis[a + 1][ch]));
  return c;
}

Result<std::vector<uint8_t>> RenderDistanceRgb(const DistanceImage& image, const MotionGraph* graph,
                                               const MotionDatabase& database, const DistancePngOptions& options) {
  const int w = image.width, h = image.height;
  if (w <= 0 || h <= 0)
    return MakeError(ErrorCode::kInvalidArgument,
                     "distance image: empty (" + std::to_string(w) + " x " + std::to_string(h) + " pixels)");
  if (image.values.size() != static_cast<size_t>(w) * h)
    return MakeError(ErrorCode::kInvalidArgument, "distance image: expected " +
                                                      std::to_string(static_cast<size_t>(w) * h) + " values, got " +
                                                      std::to_string(image.values.size()));
  const double scale = options.scale_max > 0 ? options.scale_max : AutoScale(image.values);
  std::vector<uint8_t> rgb(static_cast<size_t>(w) * h * 3);
  auto put = [&](int x, int y, const std::array<uint8_t, 3>& c) {
    if (x < 0 || y < 0 || x >= w || y >= h) return;
    uint8_t* p = &rgb[(static_cast<size_t>(y) * w + x) * 3];
    p[0] = c[0];
    p[1] = c[1];
    p[2] = c[2];
  };
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float v = image.values[static_cast<size_t>(y) * w + x];
      put(x, y, std::isfinite(v) ? DistanceColour(v / scale) : kUndefinedGrey);
    }
  const long long n = database.num_frames();
  if (n <= 0) return MakeError(ErrorCode::kInvalidArgument, "distance image: empty database");
  auto col_of = [&](long long g) { return static_cast<int>(std::floor(static_cast<double>(g) * w / n)); };
  auto row_of = [&](long long g) { return static_cast<int>(std::floor(static_cast<double>(g) * h / n)); };
  // Clip boundaries (skip the first clip: its boundary is the image edge).
  int last_x = 0, last_y = 0;
  for (size_t c = 1; c + 1 < database.clip_offset.size(); ++c) {
    const int x = col_of(database.clip_offset[c]), y = row_of(database.clip_offset[c]);
    if (x - last_x < kMinBoundarySpacing || y - last_y < kMinBoundarySpacing) continue;
    last_x = x;
    last_y = y;
    for (int q = 0; q < h; ++q) put(x, q, kBoundaryColour);
    for (int q = 0; q < w; ++q) put(q, y, kBoundaryColour);
  }
  if (graph) {
    const int r = std::max(0, options.dot_radius);
    for (const Transition& t : graph->transitions()) {
      if (t.from_clip < 0 || t.to_clip < 0 || t.from_clip + 1 >= static_cast<int>(database.clip_offset.size()) ||
          t.to_clip + 1 >= static_cast<int>(database.clip_offset.size()))
        continue;
      const int y = row_of(database.clip_offset[t.from_clip] + t.from_frame);
      const int x = col_of(database.clip_offset[t.to_clip] + t.to_frame - t.window + 1);
      for (int dy = -r; dy <= r; ++dy)
        for (int dx = -r; dx <= r; ++dx) put(x + dx, y + dy, kTransitionColour);
    }
  }
  return rgb;
}

Result<std::string> EncodeDistancePng(const DistanceImage& image, const MotionGraph* graph,
                                      const MotionDatabase& database, const DistancePngOptions& options) {
  auto rgb = RenderDistanceRgb(image, graph, database, options);
  if (!rgb.ok()) return rgb.error();
  // libpng's simplified API: no setjmp/longjmp in our code.
  png_image png{};
  png.version = PNG_IMAGE_VERSION;
  png.width = static_cast<png_uint_32>(image.width);
  png.height = static_cast<png_uint_32>(image.height);
  png.format = PNG_FORMAT_RGB;
  png_alloc_size_t size = 0;
  const png_int_32 stride = image.width * 3;
  if (!png_image_write_to_memory(&png, nullptr, &size, 0, rgb->data(), stride, nullptr) || size == 0) {
    std::string msg = png.message;
    png_image_free(&png);
    return MakeError(ErrorCode::kInternal, "distance image: libpng: " + msg);
  }
  std::string out(size, '\0');
  if (!png_image_write_to_memory(&png, out.data(), &size, 0, rgb->data(), stride, nullptr)) {
    std::string msg = png.message;
    png_image_free(&png);
    return MakeError(ErrorCode::kInternal, "distance image: libpng: " + msg);
  }
  png_image_free(&png);
  out.resize(size);
  return out;
}

Status WriteDistancePng(const DistanceImage& image, const MotionGraph* graph, const MotionDatabase& database,
                        const std::filesystem::path& path, const DistancePngOptions& options) {
  auto bytes = EncodeDistancePng(image, graph, database, options);
  if (!bytes.ok()) return bytes.error();
  return core::WriteFileAtomic(path, bytes.value());
}

}  // namespace mg::graph
