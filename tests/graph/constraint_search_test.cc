// Timed constraints: the pose schedule's time-expanded feasibility against a
// brute force, and pose / location / duration constraints met by Synthesize on
// cases with a known answer (and reported unsatisfiable when they cannot be).
#include "graph/constraint_search.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>

#include "core/locomotion_generator.h"
#include "core/rotation.h"
#include "generated_graph.h"
#include "graph/graph_builder.h"
#include "graph/synthesis.h"

namespace mg::graph {
namespace {

class ConstraintTest : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_NE(test::GeneratedGraph(), nullptr); }
  static const MotionGraph& G() { return *test::GeneratedGraph(); }
  static double Dt() { return G().database().frame_time; }
  // A kept clip edge of clip `name` at least `min_frames` long (its index), or -1.
  static int ClipEdge(const std::string& name, int min_frames) {
    const int c = G().database().FindClip(name);
    for (int e = 0; e < G().num_edges(); ++e)
      if (G().edge(e).kind == EdgeKind::kClip && G().edge(e).clip == c && G().edge(e).num_frames >= min_frames) return e;
    return -1;
  }
  static SynthesisOptions Fast() {
    SynthesisOptions so;
    so.render = false;
    so.search.deadline_ms = 0;
    return so;
  }
};

// Output frames at which clip frame (clip, frame) plays in the walk (clip edges only).
std::vector<int> PlayFrames(const MotionGraph& g, const Walk& w, int frames, int clip, int frame) {
  std::vector<int> out;
  int f = 0;
  for (int e : w.edges) {
    const Edge& ed = g.edge(e);
    if (ed.kind == EdgeKind::kClip && ed.clip == clip && frame >= ed.begin && frame < ed.end && f + frame - ed.begin < frames)
      out.push_back(f + frame - ed.begin);
    f += ed.num_frames;
  }
  return out;
}

TEST_F(ConstraintTest, PosesAreMetInOrder) {
  const int e1 = ClipEdge("walk_left_60", 1), e2 = ClipEdge("walk_right_30", 1);
  ASSERT_GE(e1, 0);
  ASSERT_GE(e2, 0);
  const Edge& a = G().edge(e1);
  const Edge& b = G().edge(e2);
  SynthesisRequest r;
  r.poses.push_back({"walk_left_60", a.begin, 3.0, 0.2});
  r.poses.push_back({"walk_right_30", b.begin, 6.0, 0.2});
  auto res = Synthesize(G(), r, Fast());
  ASSERT_TRUE(res.ok()) << res.error().message;
  const SynthesisReport& rep = res->report;
  // Independently: each target frame plays inside its window, in order.
  const auto p1 = PlayFrames(G(), res->walk, rep.frames, a.clip, a.begin);
  const auto p2 = PlayFrames(G(), res->walk, rep.frames, b.clip, b.begin);
  auto in = [&](const std::vector<int>& fs, double t, double tol, int after) {
    for (int f : fs)
      if (f > after && std::abs(f * Dt() - t) <= tol + 1e-9) return f;
    return -1;
  };
  const int f1 = in(p1, 3.0, 0.2, -1);
  ASSERT_GE(f1, 0);
  EXPECT_GE(in(p2, 6.0, 0.2, f1), 0);
  // Constraint-only: the walk ends at the last window's end.
  EXPECT_EQ(rep.frames, static_cast<int>(std::floor((6.2 + 1e-9) / Dt())) + 1);
  ASSERT_EQ(rep.constraints.size(), 2u);
  for (const auto& c : rep.constraints) {
    EXPECT_EQ(c.kind, ConstraintKind::kPose);
    EXPECT_TRUE(c.satisfied) << c.detail;
    EXPECT_LE(c.error, 0.2 + 1e-9);
  }
}

TEST_F(ConstraintTest, UnreachablePoseIsUnsatisfiable) {
  // A frame deep inside a clip other than the start's cannot play at t = 0.
  const int start_clip = G().node(G().default_start_node()).clip;
  int e = -1;
  for (int i = 0; i < G().num_edges() && e < 0; ++i)
    if (G().edge(i).kind == EdgeKind::kClip && G().edge(i).clip != start_clip) e = i;
  ASSERT_GE(e, 0);
  SynthesisRequest r;
  r.poses.push_back({G().database().sources[G().edge(e).clip].name, G().edge(e).begin, 0.0, 0.0});
  auto res = Synthesize(G(), r, Fast());
  ASSERT_FALSE(res.ok());
  EXPECT_EQ(res.error().code, ErrorCode::kUnsatisfiable);
  EXPECT_NE(res.error().message.find("poses[0]"), std::string::npos) << res.error().message;
  EXPECT_NE(res.error().message.find("nearest reachable time"), std::string::npos) << res.error().message;
}

// Location: where the start clip itself is 2 s in (no path, own coordinates).
TEST_F(ConstraintTest, LocationWithKnownAnswer) {
  const int e = ClipEdge("walk_straight", 1);
  ASSERT_GE(e, 0);
  const int c = G().edge(e).clip;
  const int f0 = G().node(G().edge(e).source).frame;
  const auto& fl = G().database().floor[c];
  const int later = std::min<int>(f0 + static_cast<int>(std::lround(2.0 / Dt())), fl.position.size() - 1);
  SynthesisRequest r;
  r.start = StartSpec{"walk_straight", f0};
  LocationConstraint lc;
  lc.position = fl.position[later];
  lc.time_s = (later - f0) * Dt();
  lc.facing_rad = core::WrapAngle(fl.heading[later]);
  lc.facing_tolerance_rad = 0.3;
  r.locations.push_back(lc);
  auto res = Synthesize(G(), r, Fast());
  ASSERT_TRUE(res.ok()) << res.error().message;
  const double bl = G().database().skeleton->CharacteristicLength();
  const auto s = WalkFloorSamples(G(), res->walk);
  const int fr = static_cast<int>(std::lround(lc.time_s / Dt()));
  ASSERT_LT(fr, static_cast<int>(s.size()));
  const double err = (s[fr].position - lc.position).norm();
  EXPECT_LE(err, 0.25 * bl);
  bool loc = false, face = false;
  for (const auto& ce : res->report.constraints) {
    if (ce.kind == ConstraintKind::kLocation) {
      loc = true;
      EXPECT_TRUE(ce.satisfied);
      EXPECT_NEAR(ce.error, err, 1e-9);
    }
    if (ce.kind == ConstraintKind::kFacing) {
      face = true;
      EXPECT_TRUE(ce.satisfied) << ce.detail;
    }
  }
  EXPECT_TRUE(loc && face);
}

// A path and a location off it that pull apart: the first search weighs the
// path more and misses the location; the retries with a higher location weight
// meet it, and the walk still covers the path.
// The location was re-chosen when the body length came to be read from the frames
// (issue 10): at (0.4, 1.4) bl the first search misses it and the retries meet it 0.19 bl
// away (tolerance 0.25 bl), progress 0.996.
TEST_F(ConstraintTest, LocationOffThePathIsMetByRetries) {
  const double bl = G().database().skeleton->CharacteristicLength();
  SynthesisRequest r;
  r.path = {{0, 0}, {0, 20 * bl}};
  // The retries share the request's deadline: one no search reaches, so the result does not
  // depend on the machine's speed (under ASan the default 2000 ms ran out before the retries).
  r.deadline_ms = 60000;
  LocationConstraint lc;
  lc.position = {0.4 * bl, 1.4 * bl};  // within 3 s of walking (about 1.4 bl)
  lc.time_s = 3.0;
  lc.tolerance = 0.25 * bl;
  r.locations.push_back(lc);
  const auto location_check = [](const SynthesisReport& rep) {
    for (const auto& ce : rep.constraints)
      if (ce.kind == ConstraintKind::kLocation) return ce;
    return ConstraintError{};
  };
  SynthesisOptions once = Fast();
  once.location_retries = 0;
  once.search.location_weight = 1.0;
  auto a = Synthesize(G(), r, once);
  ASSERT_FALSE(a.ok()) << "the case no longer needs the retries: make the location pull harder";
  EXPECT_EQ(a.error().code, ErrorCode::kUnsatisfiable);
  EXPECT_NE(a.error().message.find("constraints.locations[0]: not met"), std::string::npos) << a.error().message;

  SynthesisOptions retried = once;
  retried.location_retries = 2;  // weights 10 and 100
  auto b = Synthesize(G(), r, retried);
  ASSERT_TRUE(b.ok()) << b.error().message;
  const ConstraintError ce = location_check(b->report);
  EXPECT_EQ(ce.kind, ConstraintKind::kLocation);
  EXPECT_TRUE(ce.satisfied) << ce.detail;
  EXPECT_LE(ce.error, 0.25 * bl);
  EXPECT_GE(b->report.progress, 0.95);
}

TEST_F(ConstraintTest, FarLocationIsUnsatisfiable) {
  SynthesisRequest r;
  LocationConstraint lc;
  lc.position = {1e5, 0};
  lc.time_s = 1.0;
  r.locations.push_back(lc);
  auto res = Synthesize(G(), r, Fast());
  ASSERT_FALSE(res.ok());
  EXPECT_EQ(res.error().code, ErrorCode::kUnsatisfiable);
  EXPECT_NE(res.error().message.find("locations[0]"), std::string::npos) << res.error().message;
  EXPECT_NE(res.error().message.find("best error"), std::string::npos) << res.error().message;
}

TEST_F(ConstraintTest, DurationIsExact) {
  for (double T : {2.5, 4.0}) {
    SCOPED_TRACE(T);
    SynthesisRequest r;
    r.duration_s = T;
    auto a = Synthesize(G(), r, Fast());
    ASSERT_TRUE(a.ok()) << a.error().message;
    EXPECT_EQ(a->report.frames, static_cast<int>(std::lround(T / Dt())) + 1);
    r.path = {{0, 0}, {0, 1000}};  // longer than T allows: the path is followed as far as T goes
    auto b = Synthesize(G(), r, Fast());
    ASSERT_TRUE(b.ok()) << b.error().message;
    EXPECT_EQ(b->report.frames, static_cast<int>(std::lround(T / Dt())) + 1);
    EXPECT_LT(b->report.progress, 1.0);
    EXPECT_GT(b->report.progress, 0.07 * T);
    bool dur = false;
    for (const auto& ce : b->report.constraints)
      if (ce.kind == ConstraintKind::kDuration) {
        dur = true;
        EXPECT_TRUE(ce.satisfied);
        EXPECT_LE(ce.error, Dt());
      }
    EXPECT_TRUE(dur);
  }
  // With rendering at another frame rate the output still lasts T (+- one output frame).
  SynthesisRequest r;
  r.duration_s = 3.0;
  r.fps = 60;
  SynthesisOptions so;
  so.search.deadline_ms = 0;
  auto c = Synthesize(G(), r, so);
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_NEAR(c->report.duration_s, 3.0, 1.0 / 60 + 1e-9);
  EXPECT_NEAR(c->report.fps, 60, 1e-9);
}

// A pose and a duration together, and a path with a pose on the way.
TEST_F(ConstraintTest, Combinations) {
  const int e = ClipEdge("walk_left_30", 1);
  ASSERT_GE(e, 0);
  const Edge& ed = G().edge(e);
  const std::string name = G().database().sources[ed.clip].name;
  SynthesisRequest r;
  r.duration_s = 5.0;
  r.poses.push_back({name, ed.begin, 2.0, 0.3});
  auto a = Synthesize(G(), r, Fast());
  ASSERT_TRUE(a.ok()) << a.error().message;
  EXPECT_EQ(a->report.frames, static_cast<int>(std::lround(5.0 / Dt())) + 1);
  bool ok = false;
  for (int f : PlayFrames(G(), a->walk, a->report.frames, ed.clip, ed.begin)) ok = ok || std::abs(f * Dt() - 2.0) <= 0.3 + 1e-9;
  EXPECT_TRUE(ok);

  SynthesisRequest p;
  p.path = {{0, 0}, {0, 800}};
  p.poses.push_back({name, ed.begin, 2.0, 0.5});
  auto b = Synthesize(G(), p, Fast());
  ASSERT_TRUE(b.ok()) << b.error().message;
  ok = false;
  for (int f : PlayFrames(G(), b->walk, b->report.frames, ed.clip, ed.begin)) ok = ok || std::abs(f * Dt() - 2.0) <= 0.5 + 1e-9;
  EXPECT_TRUE(ok);
  EXPECT_GE(b->report.progress, 0.95);
}

// PoseSchedule::Feasible against enumerating every walk on a small graph.
TEST_F(ConstraintTest, FeasibilityMatchesBruteForce) {
  // A sub-problem on the generated graph: short windows near the start.
  const int start = G().default_start_node();
  std::mt19937 rng(5);
  int checked = 0, feasible = 0;
  for (int trial = 0; trial < 40; ++trial) {
    // A random walk from the start picks an edge and the frame it starts at;
    // the window is placed near that frame (sometimes it misses).
    int node = start, f = 0, e = -1, at = 0;
    const int steps = 1 + static_cast<int>(rng() % 6);
    for (int k = 0; k < steps; ++k) {
      const auto out = G().out_edges(node);
      e = out[rng() % out.size()];
      at = f;
      f += G().edge(e).num_frames;
      node = G().edge(e).target;
    }
    const Edge& ed = G().edge(e);
    if (ed.kind != EdgeKind::kClip) continue;
    PoseTarget t;
    t.edge = e;
    t.clip = ed.clip;
    t.frame = ed.begin;
    t.offset = 0;
    t.latest = std::max(0, at + static_cast<int>(rng() % 7) - 3);
    t.earliest = std::max(0, t.latest - static_cast<int>(rng() % 3));
    auto ps = PoseSchedule::Build(G(), {t});
    ASSERT_TRUE(ps.ok());
    // Brute force: can edge e start at a frame in [earliest, latest]?
    bool found = false;
    std::function<void(int, int)> rec = [&](int node, int f) {
      if (found || f > t.latest) return;
      for (int x : G().out_edges(node)) {
        if (x == e && f >= t.earliest) {
          found = true;
          return;
        }
        rec(G().edge(x).target, f + G().edge(x).num_frames);
      }
    };
    rec(start, 0);
    EXPECT_EQ((*ps)->Feasible(0, 0, start), found) << "edge " << e << " window " << t.earliest << ".." << t.latest;
    ++checked;
    feasible += found;
    if (!found) {
      const auto fail = (*ps)->Diagnose(start, 60);
      EXPECT_EQ(fail.target, 0);
      if (fail.nearest_frame >= 0) {
        EXPECT_TRUE(fail.nearest_frame < t.earliest || fail.nearest_frame > t.latest);
      }
    }
  }
  EXPECT_GT(checked, 5);
  EXPECT_GT(feasible, 0);
  EXPECT_LT(feasible, checked);
}

TEST_F(ConstraintTest, ResolvePoseTargetsErrors) {
  auto bad = ResolvePoseTargets(G(), {{"nope", 0, 1, 0.1}});
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().message, "constraints.poses[0].clip: unknown clip 'nope'");
  const int n = G().database().clips[0].num_frames();
  auto out = ResolvePoseTargets(G(), {{G().database().sources[0].name, n + 5, 1, 0.1}});
  ASSERT_FALSE(out.ok());
  EXPECT_EQ(out.error().code, ErrorCode::kInvalidArgument);
  // Sorted by time; windows in frames.
  const std::string c = G().database().sources[G().node(0).clip].name;
  auto ok = ResolvePoseTargets(G(), {{c, G().node(0).frame, 3.0, 0.1}, {c, G().node(0).frame, 1.0, 0.0}});
  ASSERT_TRUE(ok.ok()) << ok.error().message;
  ASSERT_EQ(ok->size(), 2u);
  EXPECT_EQ((*ok)[0].index, 1);
  EXPECT_EQ((*ok)[0].earliest, 30);
  EXPECT_EQ((*ok)[0].latest, 30);
  EXPECT_EQ((*ok)[1].earliest, 87);
  EXPECT_EQ((*ok)[1].latest, 93);
}

}  // namespace
}  // namespace mg::graph
