// The distance-matrix picture (Kovar et al. 2002, fig. 2) as a PNG, via libpng.
//
// Geometry (DistanceImage below; the transition finder fills it): the matrix of relative window
// costs D(a, b) over window starts (global frames), min-pooled into width x height
// pixels; global frame g falls in column floor(g * width / N) and row
// floor(g * height / N), N = database.num_frames(). Transition A_i -> B_j sits at row
// global(i), column global(j) - k + 1 (window ending at B_j).
//
// Colours (8-bit RGB):
// - distance d (relative: RMS point distance / body length): t = min(d / d_max, 1) with
//   d_max = options.scale_max, or when 0 the 95th percentile of the finite values; t is
//   mapped through a viridis-like ramp reversed, so similar poses (t = 0) are bright
//   yellow (253, 231, 37) and dissimilar ones (t = 1) dark purple (68, 1, 84).
// - +inf (undefined: window runs past a clip end, excluded diagonal band, not a
//   candidate) is neutral grey kUndefinedGrey.
// - clip boundaries: 1-pixel lines in kBoundaryColour (white) at the first row and column
//   of every clip but the first (a line less than 3 pixels after the previous drawn one
//   is skipped, so many tiny clips do not hide the picture).
// - kept transitions of `graph` (when given): filled squares of side 2 * dot_radius + 1
//   in kTransitionColour (pure red, not on the ramp) centred on the transition's pixel.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/result.h"

namespace mg::graph {

struct MotionDatabase;
class MotionGraph;

// Min-pooled relative cost over window starts: pixel (r, c) covers rows
// a in [r * frames_per_pixel, (r + 1) * frames_per_pixel) and columns b likewise
// (pixel of global frame g: floor(g * width / num_frames)). A transition
// A_i -> B_j sits at row global(i), column global(j) - k + 1. Symmetric.
// Candidate mode only knows the evaluated pairs; the rest is +inf.
struct DistanceImage {
  int width = 0, height = 0;
  std::vector<float> values;  // row-major, relative cost, +inf where undefined
  double frames_per_pixel = 1;
};

inline constexpr std::array<uint8_t, 3> kUndefinedGrey{128, 128, 128};
inline constexpr std::array<uint8_t, 3> kBoundaryColour{255, 255, 255};
inline constexpr std::array<uint8_t, 3> kTransitionColour{255, 0, 0};

struct DistancePngOptions {
  double scale_max = 0;  // relative distance mapped to the dark end; 0 = 95th percentile
  int dot_radius = 1;    // transition marks: (2r+1) x (2r+1) pixels
};

// Ramp colour for t in [0, 1] (clamped; NaN gives the grey).
std::array<uint8_t, 3> DistanceColour(double t);

// The picture as RGB8 rows (width * height * 3 bytes), before PNG encoding.
// Fails with kInvalidArgument when the image is empty, its value count is not
// width * height, or the database is empty.
Result<std::vector<uint8_t>> RenderDistanceRgb(const DistanceImage& image, const MotionGraph* graph,
                                               const MotionDatabase& database, const DistancePngOptions& options = {});

// PNG file bytes (in memory, e.g. for the HTTP server).
Result<std::string> EncodeDistancePng(const DistanceImage& image, const MotionGraph* graph,
                                      const MotionDatabase& database, const DistancePngOptions& options = {});

// Writes the PNG atomically (core::WriteFileAtomic).
Status WriteDistancePng(const DistanceImage& image, const MotionGraph* graph, const MotionDatabase& database,
                        const std::filesystem::path& path, const DistancePngOptions& options = {});

}  // namespace mg::graph
