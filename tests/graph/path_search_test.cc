// Path search: the objective, exactness of the best-first branch and bound
// against exhaustive enumeration on random small graphs, the greedy baseline,
// determinism, limits.
#include "graph/path_search.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <memory>
#include <optional>
#include <random>

#include "core/locomotion_generator.h"
#include "core/rotation.h"
#include "generated_graph.h"
#include "graph/graph_builder.h"
#include "graph/search_tables.h"
#include "graph/walk.h"

namespace mg::graph {
namespace {

using core::Channel;

// SearchWalk and EvaluateWalk with the graph's tables built for the call (a
// server builds them once per graph: ServingGraph).
SearchTables TablesFor(const MotionGraph& g) { return ComputeSearchTables(g, DefaultReachFrames(g)); }
Result<SearchOutcome> SearchWalk(const MotionGraph& g, const SearchProblem& pb, const PathSearchOptions& o,
                                 const std::atomic<bool>* cancel = nullptr) {
  return graph::SearchWalk(g, TablesFor(g), pb, o, cancel);
}
WalkCost EvaluateWalk(const MotionGraph& g, const SearchProblem& pb, const PathSearchOptions& o, const Walk& w) {
  return graph::EvaluateWalk(g, TablesFor(g), pb, o, w);
}

core::SkeletonPtr SmallSkeleton() {
  std::vector<core::Joint> j(3);
  j[0].name = "Hips";
  j[0].channels = {Channel::kXposition, Channel::kYposition, Channel::kZposition,
                   Channel::kZrotation, Channel::kYrotation, Channel::kXrotation};
  j[1].name = "LeftLeg";
  j[1].parent = 0;
  j[1].offset = {4, -2, 0};
  j[1].channels = {Channel::kZrotation, Channel::kYrotation, Channel::kXrotation};
  j[1].end_site = Eigen::Vector3d(0, -16, 1);
  j[2].name = "RightLeg";
  j[2].parent = 0;
  j[2].offset = {-4, -2, 0};
  j[2].channels = {Channel::kZrotation, Channel::kYrotation, Channel::kXrotation};
  j[2].end_site = Eigen::Vector3d(0, -16, 1);
  auto sk = core::Skeleton::Create(std::move(j));
  EXPECT_TRUE(sk.ok());
  return std::make_shared<const core::Skeleton>(std::move(sk).value());
}

// A clip whose hips travel at `speed` units/frame while turning at `turn` rad/frame,
// starting with yaw `yaw0`.
core::Motion TurningClip(const core::SkeletonPtr& sk, int frames, double speed, double turn, double phase,
                         const std::string& name, double yaw0 = 0) {
  core::Motion m(sk, 1.0 / 30, frames);
  m.set_name(name);
  Eigen::Vector2d p(0, 0);
  double yaw = yaw0;
  for (int f = 0; f < frames; ++f) {
    m.translation(f, 0) = Eigen::Vector3d(p.x(), 18 + 0.3 * std::sin(0.5 * f + phase), p.y());
    m.rotation(f, 0) = core::YawRotation(yaw);
    const double a = 0.4 * std::sin(0.3 * f + phase);
    m.rotation(f, 1) = Eigen::Quaterniond(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()));
    m.rotation(f, 2) = Eigen::Quaterniond(Eigen::AngleAxisd(-a, Eigen::Vector3d::UnitX()));
    p += speed * Eigen::Vector2d(std::sin(yaw), std::cos(yaw));
    yaw += turn;
  }
  return m;
}

// A random strongly connected little graph: 3 clips, random transitions.
// one_heading: every clip keeps yaw 0.3 and no transition turns, so every walk
// from a node with identity W0 heads 0.3 rad at every frame.
MotionGraphPtr RandomGraph(uint32_t seed, int window = 4, bool one_heading = false) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  auto db = std::make_shared<MotionDatabase>();
  auto sk = SmallSkeleton();
  db->skeleton = sk;
  for (int c = 0; c < 3; ++c) {
    const std::string name = "c" + std::to_string(c);
    const double speed = 0.8 + 0.6 * u(rng), turn = (u(rng) - 0.5) * 0.06, phase = u(rng) * 6;
    db->clips.push_back(one_heading ? TurningClip(sk, 40, speed, 0, phase, name, 0.3) : TurningClip(sk, 40, speed, turn, phase, name));
    db->sources.push_back({name, "", 0, 0, 30});
  }
  EXPECT_TRUE(db->Finalize().ok());
  std::vector<Transition> ts;
  for (int t = 0; t < 40; ++t) {
    Transition tr;
    tr.from_clip = static_cast<int>(u(rng) * 3);
    tr.to_clip = static_cast<int>(u(rng) * 3);
    tr.from_frame = static_cast<int>(u(rng) * (40 - window));
    tr.to_frame = window - 1 + static_cast<int>(u(rng) * (40 - window - 1));
    tr.cost = static_cast<float>(0.01 + 0.05 * u(rng));
    tr.align = {(u(rng) - 0.5) * 0.4, (u(rng) - 0.5) * 4, (u(rng) - 0.5) * 4};
    if (one_heading) tr.align.theta = 0;
    ts.push_back(tr);
  }
  // Close the loop so the graph has a large SCC: end of each clip to the start of the next.
  for (int c = 0; c < 3; ++c) {
    Transition tr;
    tr.from_clip = c;
    tr.from_frame = 40 - window - 1;
    tr.to_clip = (c + 1) % 3;
    tr.to_frame = window;
    tr.cost = 0.02f;
    tr.align = {one_heading ? 0.0 : 0.05, 1, 1};
    ts.push_back(tr);
  }
  auto g = MotionGraph::Build(db, ts, {window});
  EXPECT_TRUE(g.ok()) << (g.ok() ? "" : g.error().message);
  return g.ok() ? g.value() : nullptr;
}

// Starts at the node's own floor position; a path from there, gently bent.
SearchProblem ProblemOn(const MotionGraph& g, uint32_t seed, double length) {
  std::mt19937 rng(seed * 7 + 1);
  std::uniform_real_distribution<double> u(-1, 1);
  SearchProblem pb;
  pb.start_node = g.default_start_node();
  const Node n = g.node(pb.start_node);
  const auto& fl = g.database().floor[n.clip];
  Eigen::Vector2d p = fl.position[n.frame];
  double h = fl.heading[n.frame];
  std::vector<Eigen::Vector2d> pts = {p};
  for (int i = 0; i < 3; ++i) {
    h += 0.4 * u(rng);
    p += (length / 3) * Eigen::Vector2d(std::sin(h), std::cos(h));
    pts.push_back(p);
  }
  pb.path = Polyline(pts);
  pb.max_frames = 400;
  return pb;
}

PathSearchOptions ExactOptions() {
  PathSearchOptions o;
  o.tolerance_bl = 0;
  o.relative_tolerance = 0;
  o.merge_cell_bl = 0;
  o.beam_width = 0;
  o.deadline_ms = 0;
  o.max_expansions = 0;
  return o;
}

// The objective by hand on a one-clip walk: J = sum(d^2 + lambda) with d the
// distance to the polyline point at the walk's own arc length.
TEST(EvaluateWalkTest, MatchesTheDefinition) {
  auto g = RandomGraph(3);
  ASSERT_TRUE(g);
  SearchProblem pb = ProblemOn(*g, 3, 40);
  pb.end_frame = 25;
  PathSearchOptions opt = ExactOptions();
  Walk w;
  w.start_node = pb.start_node;
  int n = pb.start_node;
  while (static_cast<int>(WalkFloorSamples(*g, w).size()) < 25) {
    const int e = g->out_edges(n)[0];
    w.edges.push_back(e);
    n = g->edge(e).target;
  }
  const WalkCost wc = EvaluateWalk(*g, pb, opt, w);
  EXPECT_TRUE(wc.ended);
  EXPECT_EQ(wc.frames, 25);
  const auto s = WalkFloorSamples(*g, w);
  const double bl = g->database().skeleton->CharacteristicLength();
  const double lambda = std::pow(opt.time_weight * bl, 2);
  double J = 0, a = 0;
  int seg = 0;
  int transitions = 0;
  double tcost = 0;
  for (int e : w.edges)
    if (g->edge(e).kind == EdgeKind::kTransition) {
      ++transitions;
      tcost += opt.transition_weight * g->window_frames() * std::pow(g->edge(e).cost * bl, 2);
    }
  for (int f = 0; f < 25; ++f) {
    if (f > 0) a += (s[f].position - s[f - 1].position).norm();
    J += (s[f].position - pb.path.At(std::min(a, pb.path.length()), &seg)).squaredNorm() + lambda;
  }
  // Distance not covered, at the graph's mean clip speed.
  double len = 0, frames = 0;
  for (int e = 0; e < g->num_edges(); ++e)
    if (g->edge(e).kind == EdgeKind::kClip) {
      len += g->edge(e).length;
      frames += g->edge(e).num_frames;
    }
  const double end_tol = opt.end_tolerance_bl * bl, extra = opt.end_extra_bl * bl;
  const double L = pb.path.length();
  const double R = std::max({0.0, L - a, std::min((s[24].position - pb.path.points().back()).norm() - end_tol, L + extra - a)});
  J += lambda * R / (len / frames) + tcost;
  EXPECT_NEAR(wc.cost, J, 1e-6 * J);
  (void)transitions;
}

// The same problem searched best-first with `exact` and exhaustively with the
// same options (SearchMode::kExhaustive), checked to give the same walk and cost;
// nullopt (a failure recorded) when either search fails.
struct BothSearches {
  SearchOutcome exact, exhaustive;
};
std::optional<BothSearches> SearchBothWays(const MotionGraph& g, const SearchProblem& pb, const PathSearchOptions& exact,
                                           uint32_t seed) {
  PathSearchOptions exh = exact;
  exh.mode = SearchMode::kExhaustive;
  auto a = SearchWalk(g, pb, exact);
  auto b = SearchWalk(g, pb, exh);
  EXPECT_TRUE(a.ok() && b.ok()) << "seed " << seed;
  if (!a.ok() || !b.ok()) return std::nullopt;
  EXPECT_EQ(a->walk.edges, b->walk.edges) << "seed " << seed;
  EXPECT_DOUBLE_EQ(a->cost, b->cost) << "seed " << seed;
  return BothSearches{std::move(a).value(), std::move(b).value()};
}

// Exact best-first search (no tolerance, no merging) returns the same walk and
// cost as enumerating every extension, round after round.
TEST(PathSearchTest, BranchAndBoundEqualsExhaustiveOnRandomGraphs) {
  for (uint32_t seed = 1; seed <= 16; ++seed) {
    auto g = RandomGraph(seed);
    ASSERT_TRUE(g);
    SearchProblem pb = ProblemOn(*g, seed, 45);
    PathSearchOptions exact = ExactOptions();
    exact.horizon_s = 0.8;
    exact.commit_s = 0.2;
    exact.seed = seed;
    const auto r = SearchBothWays(*g, pb, exact, seed);
    ASSERT_TRUE(r);
    const SearchOutcome* a = &r->exact;
    const SearchOutcome* b = &r->exhaustive;
    EXPECT_LT(a->stats.expanded, b->stats.expanded) << "seed " << seed;  // pruning did something
    EXPECT_GT(b->stats.expanded, 50 * b->stats.rounds) << "seed " << seed;  // a search worth the name
    EXPECT_TRUE(ValidateWalk(*g, a->walk).ok());
    EXPECT_NEAR(EvaluateWalk(*g, pb, exact, a->walk).cost, a->cost, 1e-9 * a->cost);
  }
}

// The same on paths far longer than a round can see (and than the 8 s reach
// table): there Bound's count of the frames left at the sustained rate and its
// bound of Tail's deviation at the round's cut decide most of the pruning
// (Searcher::Bound, TailDeviationBound), and they must stay below every
// completion's score or the best-first search would miss the rounds' optima.
TEST(PathSearchTest, BranchAndBoundEqualsExhaustiveOnLongPaths) {
  for (uint32_t seed = 1; seed <= 6; ++seed) {
    auto g = RandomGraph(seed);
    ASSERT_TRUE(g);
    SearchProblem pb = ProblemOn(*g, seed, 800);
    pb.max_frames = 2000;
    PathSearchOptions exact = ExactOptions();
    exact.horizon_s = 0.6;
    exact.commit_s = 0.3;
    exact.seed = seed;
    exact.stall_recovery = false;  // the exhaustive reference has none
    const auto r = SearchBothWays(*g, pb, exact, seed);
    ASSERT_TRUE(r);
    ASSERT_GT(r->exact.frames, 300) << "seed " << seed;  // longer than the reach table's 240 frames
  }
}

// Beam diversity: at most half of a frame's beam goes to one heading sector. On
// a graph where every walk keeps one heading, a beam of 2 B with sectors is
// therefore exactly the plain beam of B (same walk, same expansions), while the
// plain beam of 2 B searches more.
TEST(PathSearchTest, BeamSharesEachFrameOverHeadingSectors) {
  int wider = 0;
  for (uint32_t seed = 1; seed <= 8; ++seed) {
    auto g = RandomGraph(seed, 4, true);
    ASSERT_TRUE(g);
    SearchProblem pb = ProblemOn(*g, seed, 45);
    PathSearchOptions opt;
    opt.deadline_ms = 0;
    opt.max_expansions = 0;
    opt.merge_cell_bl = 0;
    opt.tolerance_bl = 0;
    opt.horizon_s = 0.8;
    opt.commit_s = 0.2;
    opt.beam_width = 4;
    opt.beam_heading_sectors = 8;
    PathSearchOptions plain = opt, plain_half = opt;
    plain.beam_heading_sectors = 1;
    plain_half.beam_heading_sectors = 1;
    plain_half.beam_width = 2;
    auto a = SearchWalk(*g, pb, opt);
    auto b = SearchWalk(*g, pb, plain_half);
    auto c = SearchWalk(*g, pb, plain);
    ASSERT_TRUE(a.ok() && b.ok() && c.ok());
    EXPECT_EQ(a->walk.edges, b->walk.edges) << "seed " << seed;
    EXPECT_EQ(a->stats.expanded, b->stats.expanded) << "seed " << seed;
    EXPECT_GE(c->stats.expanded, a->stats.expanded) << "seed " << seed;
    if (c->stats.expanded > a->stats.expanded) ++wider;
    EXPECT_TRUE(ValidateWalk(*g, a->walk).ok());
    EXPECT_NEAR(EvaluateWalk(*g, pb, opt, a->walk).cost, a->cost, 1e-9 * a->cost);
  }
  EXPECT_GE(wider, 4);  // the beam binds: the test can tell the two apart
}

// One round that spans the whole (fixed-length) walk finds the global optimum
// of J: checked against an independent brute force over all edge sequences.
TEST(PathSearchTest, SingleRoundIsGloballyOptimal) {
  for (uint32_t seed = 11; seed <= 22; ++seed) {
    auto g = RandomGraph(seed);
    ASSERT_TRUE(g);
    SearchProblem pb = ProblemOn(*g, seed, 30);
    pb.end_frame = 26;
    PathSearchOptions opt = ExactOptions();
    opt.horizon_s = 1.0;  // 30 frames > end_frame: one round, no tail estimate
    opt.commit_s = 1.0;
    auto res = SearchWalk(*g, pb, opt);
    ASSERT_TRUE(res.ok());
    EXPECT_EQ(res->stats.rounds, 1);
    EXPECT_EQ(res->frames, 26);
    double best = INFINITY;
    long long walks = 0;
    Walk w;
    w.start_node = pb.start_node;
    std::function<void(int, int)> rec = [&](int node, int frames) {
      if (frames >= 26) {
        ++walks;
        best = std::min(best, EvaluateWalk(*g, pb, opt, w).cost);
        return;
      }
      for (int e : g->out_edges(node)) {
        w.edges.push_back(e);
        rec(g->edge(e).target, frames + g->edge(e).num_frames);
        w.edges.pop_back();
      }
    };
    rec(pb.start_node, 0);
    ASSERT_GT(walks, 8);
    EXPECT_NEAR(res->cost, best, 1e-9 * best) << "seed " << seed;
    // With a pruning tolerance the result stays within it.
    opt.tolerance_bl = 0.05;
    auto tol = SearchWalk(*g, pb, opt);
    ASSERT_TRUE(tol.ok());
    const double bl = g->database().skeleton->CharacteristicLength();
    EXPECT_LE(tol->cost, best + 30 * std::pow(0.05 * bl, 2) + 1e-9);
  }
}

class GeneratedSetTest : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_NE(test::GeneratedGraph(), nullptr); }
  static const MotionGraph& G() { return *test::GeneratedGraph(); }
  // Problem starting at the default node placed at path[0] facing along the path.
  static SearchProblem Along(const std::vector<Eigen::Vector2d>& pts) {
    SearchProblem pb;
    pb.start_node = G().default_start_node();
    const Node n = G().node(pb.start_node);
    const auto& fl = G().database().floor[n.clip];
    const Eigen::Vector2d d = fl.position[std::min<int>(n.frame + 30, fl.position.size() - 1)] - fl.position[n.frame];
    const Eigen::Vector2d dir = pts[1] - pts[0];
    pb.start = core::AlignFloor(fl.position[n.frame], std::atan2(d.x(), d.y()), pts[0], std::atan2(dir.x(), dir.y()));
    pb.path = Polyline(pts);
    pb.max_frames = 3000;
    return pb;
  }
};

std::vector<Eigen::Vector2d> Arc(double radius, double angle, int n) {
  std::vector<Eigen::Vector2d> p;
  for (int i = 0; i <= n; ++i) {
    const double a = angle * i / n;
    p.push_back({radius * (1 - std::cos(a)), radius * std::sin(a)});
  }
  return p;
}

TEST_F(GeneratedSetTest, SearchBeatsGreedyBaseline) {
  for (const auto& pts : {Arc(400, 1.5, 30), std::vector<Eigen::Vector2d>{{0, 0}, {0, 500}, {400, 500}}}) {
    const SearchProblem pb = Along(pts);
    PathSearchOptions opt;
    opt.deadline_ms = 0;
    PathSearchOptions greedy = opt;
    greedy.mode = SearchMode::kGreedy;
    auto a = SearchWalk(G(), pb, opt);
    auto b = SearchWalk(G(), pb, greedy);
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_TRUE(a->covered);
    EXPECT_LT(a->cost, b->cost);
    // The baseline really is one edge at a time: no search beyond the greedy descent.
    EXPECT_FALSE(b->stats.budget_hit);
    // Mean squared deviation (the objective's error) is lower too.
    auto dev = [&](const SearchOutcome& o) {
      const auto s = WalkFloorSamples(G(), o.walk);
      double a = 0, sum = 0;
      int seg = 0;
      for (int f = 0; f < o.frames; ++f) {
        if (f > 0) a += (s[f].position - s[f - 1].position).norm();
        sum += (s[f].position - pb.path.At(a, &seg)).squaredNorm();
      }
      return sum / o.frames;
    };
    EXPECT_LT(dev(*a), dev(*b));
  }
}

TEST_F(GeneratedSetTest, DeterministicForASeed) {
  const SearchProblem pb = Along(Arc(500, 1.0, 20));
  PathSearchOptions opt;
  opt.deadline_ms = 0;  // no wall-clock effects
  opt.seed = 42;
  auto a = SearchWalk(G(), pb, opt);
  auto b = SearchWalk(G(), pb, opt);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->walk.edges, b->walk.edges);
  EXPECT_EQ(a->cost, b->cost);
  EXPECT_EQ(a->stats.expanded, b->stats.expanded);
}

TEST_F(GeneratedSetTest, BudgetAndDeadlineAreReported) {
  const SearchProblem pb = Along({{0, 0}, {0, 800}});
  PathSearchOptions opt;
  opt.deadline_ms = 0;
  opt.max_expansions = 40;
  auto a = SearchWalk(G(), pb, opt);
  ASSERT_TRUE(a.ok());
  EXPECT_TRUE(a->stats.budget_hit);
  EXPECT_FALSE(a->stats.deadline_hit);
  EXPECT_TRUE(a->covered);  // the rest is greedy, the walk still ends
  EXPECT_TRUE(ValidateWalk(G(), a->walk).ok());

  PathSearchOptions full;
  full.deadline_ms = 0;
  auto b = SearchWalk(G(), pb, full);
  ASSERT_TRUE(b.ok());
  EXPECT_FALSE(b->stats.budget_hit);
  EXPECT_FALSE(b->stats.deadline_hit);
  EXPECT_GT(b->stats.expanded, 40);

  PathSearchOptions timed;
  timed.deadline_ms = 1;
  auto c = SearchWalk(G(), Along({{0, 0}, {0, 3000}}), timed);
  ASSERT_TRUE(c.ok());
  EXPECT_TRUE(c->stats.deadline_hit);
  EXPECT_TRUE(c->covered);
}

TEST_F(GeneratedSetTest, CancelAndBadProblems) {
  SearchProblem pb = Along({{0, 0}, {0, 300}});
  std::atomic<bool> cancel{true};
  auto r = SearchWalk(G(), pb, {}, &cancel);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kCancelled);
  SearchProblem bad = pb;
  bad.start_node = -1;
  EXPECT_EQ(SearchWalk(G(), bad, {}).error().code, ErrorCode::kInvalidArgument);
  bad = pb;
  bad.path = Polyline();
  EXPECT_EQ(SearchWalk(G(), bad, {}).error().code, ErrorCode::kInvalidArgument);  // nothing ends the walk
  // Tables of another graph (here: of none) are refused, naming the node counts.
  auto other = graph::SearchWalk(G(), SearchTables{}, pb, {});
  ASSERT_FALSE(other.ok());
  EXPECT_EQ(other.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(other.error().message.find("tables of another graph"), std::string::npos) << other.error().message;
}

// The walk ends where the definition says: the last frame is the first with the
// length covered and the end point near; the last edge is cut there.
TEST_F(GeneratedSetTest, EndsWhenThePathIsCovered) {
  const SearchProblem pb = Along({{0, 0}, {0, 600}});
  PathSearchOptions opt;
  opt.deadline_ms = 0;
  auto r = SearchWalk(G(), pb, opt);
  ASSERT_TRUE(r.ok());
  ASSERT_TRUE(r->covered);
  const auto s = WalkFloorSamples(G(), r->walk);
  ASSERT_GE(static_cast<int>(s.size()), r->frames);
  const double bl = G().database().skeleton->CharacteristicLength();
  double a = 0;
  int first = -1;
  for (int f = 0; f < static_cast<int>(s.size()); ++f) {
    if (f > 0) a += (s[f].position - s[f - 1].position).norm();
    const double near = (s[f].position - Eigen::Vector2d(0, 600)).norm() - opt.end_tolerance_bl * bl;
    if (a >= 600 && (near <= 0 || a >= 600 + opt.end_extra_bl * bl)) {
      first = f;
      break;
    }
  }
  EXPECT_EQ(r->frames, first + 1);
  // The last edge holds the end frame (no edge after it).
  int total = 0;
  for (size_t i = 0; i + 1 < r->walk.edges.size(); ++i) total += G().edge(r->walk.edges[i]).num_frames;
  EXPECT_LT(total, r->frames);
}

}  // namespace
}  // namespace mg::graph
