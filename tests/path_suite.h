// The quality floor paths (issue 11): the four named quality paths and the random
// path suite, in the floor plane (x, z) of a Y-up world, file units = metres x upm.
// Shared by the benches (synth_quality_bench, layout_bench, mm_quality_bench: tests/ is
// on their include path) and tests/quality/quality_targets_test.cc, so all of them
// measure the same paths.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <numbers>
#include <random>
#include <string>
#include <vector>

namespace mg::bench {

using Eigen::Vector2d;

struct NamedPath {
  std::string name;
  std::vector<Vector2d> points;  // file units
};

// An arc of radius r starting at `from` with heading h (atan2(dx, dz)), turning
// by `turn` radians (positive: heading increases, towards +X), sampled every
// `step` units; appends the points after `from`.
inline void AppendArc(std::vector<Vector2d>* pts, double r, double heading, double turn, double step) {
  const Vector2d from = pts->back();
  const double sign = turn > 0 ? 1.0 : -1.0;
  // Centre: to the side the path turns to. Heading h has direction (sin h, cos h);
  // turning towards +X from +Z means the centre lies at +X: normal (cos h, -sin h).
  const Vector2d normal(std::cos(heading), -std::sin(heading));
  const Vector2d centre = from + sign * r * normal;
  const int n = std::max(2, static_cast<int>(std::ceil(std::abs(turn) * r / step)));
  for (int i = 1; i <= n; ++i) {
    const double h = heading + turn * i / n;
    const Vector2d nh(std::cos(h), -std::sin(h));
    pts->push_back(centre - sign * r * nh);
  }
}

// The four named quality paths, starting at the origin along +Z.
inline std::vector<NamedPath> NamedPaths(double upm) {
  std::vector<NamedPath> out;
  const double step = 0.1 * upm;  // polyline samples every 10 cm on curves
  out.push_back({"straight 10 m", {{0, 0}, {0, 10 * upm}}});
  out.push_back({"90-degree turn (5 m + 5 m)", {{0, 0}, {0, 5 * upm}, {5 * upm, 5 * upm}}});
  {
    std::vector<Vector2d> s{{0, 0}};
    AppendArc(&s, 3 * upm, 0.0, std::numbers::pi / 2, step);
    AppendArc(&s, 3 * upm, std::numbers::pi / 2, -std::numbers::pi / 2, step);
    out.push_back({"S curve (2 x 90 deg, r = 3 m)", s});
  }
  {
    std::vector<Vector2d> c{{0, 0}};
    AppendArc(&c, 3 * upm, 0.0, 2 * std::numbers::pi, step);
    out.push_back({"circle r = 3 m", c});
  }
  return out;
}

// ---- The random path suite (issue 11) ----------------------------------------
// 40 paths from a fixed seed, 8 of each kind, in metres (x upm):
//   corner    a leg of 3-6 m, a sharp turn of 30-150 deg, a leg of 3-6 m
//   arc       radius 1.5-5 m over 90-300 deg
//   S curve   an arc of radius 1.5-5 m over 60-150 deg, then one the other way
//             (radius and angle drawn again)
//   zigzag    3-5 legs of 2-4 m, turns of 20-110 deg alternating in direction
//   straight  5-15 m
// The first turn's direction is drawn (left or right), and every path is then
// rotated by a uniform angle and moved by up to +-20 m in x and z, so the suite
// also checks that nothing depends on the path's place in the world. The draws
// use a plain 53-bit mapping of std::mt19937_64 (fully specified by the
// standard), so the suite is the same on every platform.
struct SuitePath {
  std::string kind, what;
  std::vector<Vector2d> points;  // file units
};

class SuiteRng {
 public:
  explicit SuiteRng(uint64_t seed) : rng_(seed) {}
  double Uniform(double lo, double hi) { return lo + (hi - lo) * static_cast<double>(rng_() >> 11) * 0x1.0p-53; }
  int Int(int lo, int hi) { return std::min(hi, lo + static_cast<int>(Uniform(0, hi - lo + 1))); }  // [lo, hi]
  double Sign() { return Uniform(0, 1) < 0.5 ? -1.0 : 1.0; }

 private:
  std::mt19937_64 rng_;
};

inline std::vector<SuitePath> Suite(double upm, uint64_t seed) {
  SuiteRng rng(seed);
  const double step = 0.1 * upm;
  constexpr double kDeg = std::numbers::pi / 180;
  std::vector<SuitePath> out;
  char buf[160];
  auto line = [&](std::vector<Vector2d>* p, double heading, double len) {
    p->push_back(p->back() + len * Vector2d(std::sin(heading), std::cos(heading)));
  };
  for (int i = 0; i < 40; ++i) {
    SuitePath sp;
    std::vector<Vector2d> p{{0, 0}};
    const double sign = rng.Sign();
    const char* side = sign > 0 ? "left" : "right";  // +heading turns towards +X: left, facing +Z with +Y up (right-handed)
    switch (i % 5) {
      case 0: {
        const double a = rng.Uniform(3, 6), turn = rng.Uniform(30, 150), b = rng.Uniform(3, 6);
        line(&p, 0, a * upm);
        line(&p, sign * turn * kDeg, b * upm);
        sp.kind = "corner";
        std::snprintf(buf, sizeof buf, "%.1f m, %.0f deg %s, %.1f m", a, turn, side, b);
        break;
      }
      case 1: {
        const double r = rng.Uniform(1.5, 5), turn = rng.Uniform(90, 300);
        AppendArc(&p, r * upm, 0, sign * turn * kDeg, step);
        sp.kind = "arc";
        std::snprintf(buf, sizeof buf, "r %.1f m, %.0f deg %s", r, turn, side);
        break;
      }
      case 2: {
        const double r1 = rng.Uniform(1.5, 5), t1 = rng.Uniform(60, 150), r2 = rng.Uniform(1.5, 5), t2 = rng.Uniform(60, 150);
        AppendArc(&p, r1 * upm, 0, sign * t1 * kDeg, step);
        AppendArc(&p, r2 * upm, sign * t1 * kDeg, -sign * t2 * kDeg, step);
        sp.kind = "S curve";
        std::snprintf(buf, sizeof buf, "r %.1f m %.0f deg %s, r %.1f m %.0f deg back", r1, t1, side, r2, t2);
        break;
      }
      case 3: {
        const int legs = rng.Int(3, 5);
        double h = 0, sg = sign;
        std::string w = std::to_string(legs) + " legs:";
        for (int k = 0; k < legs; ++k) {
          if (k > 0) {
            const double turn = rng.Uniform(20, 110);
            h += sg * turn * kDeg;
            std::snprintf(buf, sizeof buf, " %s%.0f", sg > 0 ? "L" : "R", turn);
            w += buf;
            sg = -sg;
          }
          const double len = rng.Uniform(2, 4);
          line(&p, h, len * upm);
          std::snprintf(buf, sizeof buf, " %.1f m", len);
          w += buf;
        }
        sp.kind = "zigzag";
        std::snprintf(buf, sizeof buf, "%s", w.c_str());
        break;
      }
      default: {
        const double len = rng.Uniform(5, 15);
        line(&p, 0, len * upm);
        sp.kind = "straight";
        std::snprintf(buf, sizeof buf, "%.1f m", len);
        break;
      }
    }
    // Random orientation and position.
    const double theta = rng.Uniform(-std::numbers::pi, std::numbers::pi);
    const Vector2d offset(rng.Uniform(-20, 20) * upm, rng.Uniform(-20, 20) * upm);
    const double c = std::cos(theta), s = std::sin(theta);
    for (Vector2d& q : p) q = Vector2d(c * q.x() + s * q.y(), -s * q.x() + c * q.y()) + offset;
    sp.what = buf;
    char at[64];
    std::snprintf(at, sizeof at, "; at %.0f deg", theta / kDeg);
    sp.what += at;
    sp.points = std::move(p);
    out.push_back(std::move(sp));
  }
  return out;
}

// The paths as a hand's stroke or a recorded root gives them: resampled every
// `spacing` file units of arc length (both ends kept), every point after the
// first moved by Gaussian noise of standard deviation `jitter` file units on each
// axis (seeded). Kinds kept; " (stroke)" appended to the descriptions.
inline std::vector<SuitePath> Stroked(std::vector<SuitePath> paths, double spacing, double jitter, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  for (SuitePath& sp : paths) {
    const std::vector<Vector2d>& p = sp.points;
    std::vector<Vector2d> q{p.front()};
    double carry = 0;  // arc length since the last sample
    for (size_t i = 0; i + 1 < p.size(); ++i) {
      const Vector2d d = p[i + 1] - p[i];
      const double len = d.norm();
      double t = spacing - carry;
      for (; t < len; t += spacing) q.push_back(p[i] + d * (t / len));
      carry = len - (t - spacing);
    }
    if ((q.back() - p.back()).norm() > 1e-9 * spacing) q.push_back(p.back());
    for (size_t i = 1; i < q.size(); ++i) q[i] += jitter * Vector2d(noise(rng), noise(rng));
    sp.points = std::move(q);
    sp.what += " (stroke)";
  }
  return paths;
}

}  // namespace mg::bench
