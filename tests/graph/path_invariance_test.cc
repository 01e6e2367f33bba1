// Rigid-motion invariance of path following (issue 11, docs/path_search.md "Frame
// invariance"): a request whose path is rotated by any angle about any point and
// translated gives the same walk (same edges, same frame count) with its start
// moved by that transform, so every rendered frame is the reference frame moved
// rigidly and the report's figures agree. Property test over random angles and
// offsets (fixed seed), on the generated set and on the real cmu/ clips.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "core/floor_transform.h"
#include "core/rotation.h"
#include "core/travel.h"
#include "generated_graph.h"
#include "graph/graph_builder.h"
#include "graph/synthesis.h"
#include "test_data.h"

namespace mg::graph {
namespace {

using Eigen::Vector2d;

// Polylines in body lengths from the origin heading +Z; turn > 0 turns to +X.
std::vector<Vector2d> Legs(double bl, const std::vector<double>& legs, const std::vector<double>& turns_deg) {
  std::vector<Vector2d> p{{0, 0}};
  double h = 0;
  for (size_t i = 0; i < legs.size(); ++i) {
    if (i > 0) h += turns_deg[i - 1] * std::numbers::pi / 180;
    p.push_back(p.back() + legs[i] * bl * Vector2d(std::sin(h), std::cos(h)));
  }
  return p;
}

std::vector<Vector2d> Arc(double bl, double r_bl, double turn_deg) {
  std::vector<Vector2d> p;
  const double r = r_bl * bl, turn = turn_deg * std::numbers::pi / 180;
  const int n = static_cast<int>(std::ceil(std::abs(turn) * r / (0.1 * bl)));
  const double sign = turn > 0 ? 1 : -1;
  for (int i = 0; i <= n; ++i) {
    const double h = std::abs(turn) * i / n;
    p.push_back(r * Vector2d(sign * (1 - std::cos(h)), std::sin(h)));
  }
  return p;
}

struct Case {
  std::string name;
  std::vector<Vector2d> path;
  uint64_t seed = 0;
};

// Synthesizes each case as given and moved by `trials` random rigid transforms;
// the moved walks must be the reference moved.
void ExpectInvariant(const MotionGraph& g, const std::vector<Case>& cases, int trials) {
  const MotionDatabase& db = g.database();
  const double bl = db.skeleton->CharacteristicLength();
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> angle(-std::numbers::pi, std::numbers::pi), offset(-300 * bl, 300 * bl);
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    SynthesisRequest req;
    req.path = c.path;
    req.seed = c.seed;
    req.deadline_ms = 60000;  // never reached: a round stopped by the clock would not be reproducible
    auto ref = Synthesize(g, req);
    ASSERT_TRUE(ref.ok()) << ref.error().message;
    ASSERT_FALSE(ref->report.search.deadline_hit);
    const core::FloorTrajectory ref_tr = core::ComputeFloorTrajectory(ref->motion, db.travel);
    for (int t = 0; t < trials; ++t) {
      core::FloorTransform T;
      T.theta = angle(rng);
      T.tx = offset(rng);
      T.tz = offset(rng);
      SCOPED_TRACE("theta " + std::to_string(T.theta) + " offset " + std::to_string(T.tx) + ", " + std::to_string(T.tz));
      SynthesisRequest moved = req;
      for (Vector2d& p : moved.path) p = core::Apply(T, p);
      auto res = Synthesize(g, moved);
      ASSERT_TRUE(res.ok()) << res.error().message;
      EXPECT_FALSE(res->report.search.deadline_hit);
      EXPECT_EQ(res->walk.edges, ref->walk.edges);
      EXPECT_EQ(res->walk.start_node, ref->walk.start_node);
      ASSERT_EQ(res->report.frames, ref->report.frames);
      const core::FloorTransform want = core::Compose(T, ref->walk.start);
      EXPECT_NEAR(core::WrapAngle(res->walk.start.theta - want.theta), 0.0, 1e-9);
      EXPECT_NEAR(res->walk.start.tx, want.tx, 1e-5 * bl);
      EXPECT_NEAR(res->walk.start.tz, want.tz, 1e-5 * bl);
      const SynthesisReport& a = res->report;
      const SynthesisReport& b = ref->report;
      EXPECT_NEAR(a.path_error_mean_bl, b.path_error_mean_bl, 0.002);
      EXPECT_NEAR(a.path_error_max_bl, b.path_error_max_bl, 0.002);
      EXPECT_NEAR(a.progress, b.progress, 0.002);
      // Every output frame is the reference frame moved by T.
      const core::FloorTrajectory tr = core::ComputeFloorTrajectory(res->motion, db.travel);
      ASSERT_EQ(tr.position.size(), ref_tr.position.size());
      double worst = 0;
      for (size_t f = 0; f < tr.position.size(); ++f)
        worst = std::max(worst, (tr.position[f] - core::Apply(T, ref_tr.position[f])).norm());
      EXPECT_LE(worst, 1e-5 * bl);
    }
  }
}

TEST(PathInvarianceTest, GeneratedSetWalkMovesWithThePath) {
  const auto& g = test::GeneratedGraph();
  ASSERT_TRUE(g);
  const double bl = g->database().skeleton->CharacteristicLength();
  ExpectInvariant(*g, {{"corner 90 right", Legs(bl, {3, 3}, {90})}, {"zigzag", Legs(bl, {2, 2, 2}, {-70, 80}), 5}}, 3);
}

// On cmu/ the world-heading beam sectors made one 5 m + 5 m corner measure
// 0.200 bl at 0/90/180 degrees and 0.327 bl at 30 degrees (issue 11).
TEST(PathInvarianceTest, RealClipsWalkMovesWithThePath) {
  if (test::BvhFiles("cmu").empty()) MOGRAPH_DATA_MISSING() << "cmu/ clips not found under " << test::DataDir();
  auto built = BuildGraphFromFiles({test::DataDir() / "cmu"}, BuildParams{});
  ASSERT_TRUE(built.ok()) << built.error().message;
  const MotionGraph& g = *built->graph;
  const double bl = g.database().skeleton->CharacteristicLength();
  const double m = bl / 1.43;  // about a metre
  ExpectInvariant(g,
                  {{"corner 90 left 5 m + 5 m", Legs(m, {5, 5}, {-90})},
                   {"zigzag", Legs(m, {3, 2.5, 3.5}, {60, -100}), 7},
                   {"arc r 2 m 180 deg", Arc(m, 2, 180)}},
                  3);
}

}  // namespace
}  // namespace mg::graph
