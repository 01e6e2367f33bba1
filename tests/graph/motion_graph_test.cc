// MotionGraph::Build on hand-built databases: SCC pruning, CSR consistency, edge
// frames, floor samples and lengths.
#include "graph/motion_graph.h"

#include <boost/graph/adjacency_list.hpp>
#include <boost/graph/strong_components.hpp>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <set>

#include "core/rotation.h"
#include "graph/strong_components.h"

namespace mg::graph {
namespace {

using core::Channel;

core::SkeletonPtr TestSkeleton() {
  std::vector<core::Joint> j(4);
  j[0].name = "Hips";
  j[0].channels = {Channel::kXposition, Channel::kYposition, Channel::kZposition,
                   Channel::kZrotation, Channel::kYrotation, Channel::kXrotation};
  j[1].name = "Spine";
  j[1].parent = 0;
  j[1].offset = {0, 10, 0};
  j[1].channels = {Channel::kZrotation, Channel::kYrotation, Channel::kXrotation};
  j[1].end_site = Eigen::Vector3d(0, 8, 0);
  j[2].name = "LeftLeg";
  j[2].parent = 0;
  j[2].offset = {4, -2, 0};
  j[2].channels = {Channel::kZrotation, Channel::kYrotation, Channel::kXrotation};
  j[2].end_site = Eigen::Vector3d(0, -16, 1);
  j[3].name = "RightLeg";
  j[3].parent = 0;
  j[3].offset = {-4, -2, 0};
  j[3].channels = {Channel::kZrotation, Channel::kYrotation, Channel::kXrotation};
  j[3].end_site = Eigen::Vector3d(0, -16, 1);
  auto sk = core::Skeleton::Create(std::move(j));
  EXPECT_TRUE(sk.ok());
  return std::make_shared<const core::Skeleton>(std::move(sk).value());
}

// A synthetic "walk": the hips go along +Z at `speed` units per frame, legs swing.
core::Motion WalkClip(const core::SkeletonPtr& sk, int frames, double speed, double phase, const char* name) {
  core::Motion m(sk, 1.0 / 30, frames);
  m.set_name(name);
  for (int f = 0; f < frames; ++f) {
    const double a = 0.5 * std::sin(0.3 * f + phase);
    m.translation(f, 0) = Eigen::Vector3d(0.1 * std::sin(0.1 * f), 18 + 0.2 * std::cos(0.6 * f), speed * f);
    m.rotation(f, 2) = Eigen::Quaterniond(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()));
    m.rotation(f, 3) = Eigen::Quaterniond(Eigen::AngleAxisd(-a, Eigen::Vector3d::UnitX()));
    m.rotation(f, 1) = Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * a, Eigen::Vector3d::UnitY()));
  }
  return m;
}

std::shared_ptr<const MotionDatabase> Database(int clips, int frames = 60) {
  auto db = std::make_shared<MotionDatabase>();
  auto sk = TestSkeleton();
  db->skeleton = sk;
  for (int c = 0; c < clips; ++c) {
    const std::string name = std::string(1, static_cast<char>('A' + c));
    db->clips.push_back(WalkClip(sk, frames, 1.0 + 0.1 * c, 0.7 * c, name.c_str()));
    db->sources.push_back({name, "", 0, 0, 30});
  }
  EXPECT_TRUE(db->Finalize().ok());
  return db;
}

Transition T(int from_clip, int from_frame, int to_clip, int to_frame, float cost = 0.01f) {
  Transition t;
  t.from_clip = from_clip;
  t.from_frame = from_frame;
  t.to_clip = to_clip;
  t.to_frame = to_frame;
  t.cost = cost;
  t.align = {0.1, 2.0, -3.0};
  return t;
}

GraphAssemblyOptions K(int k) {
  GraphAssemblyOptions o;
  o.window_frames = k;
  return o;
}

void ExpectCsrConsistent(const MotionGraph& g) {
  int out_total = 0, in_total = 0;
  for (int n = 0; n < g.num_nodes(); ++n) {
    for (int e : g.out_edges(n)) EXPECT_EQ(g.edge(e).source, n);
    for (int e : g.in_edges(n)) EXPECT_EQ(g.edge(e).target, n);
    out_total += static_cast<int>(g.out_edges(n).size());
    in_total += static_cast<int>(g.in_edges(n).size());
    // Every kept node lies on a cycle, so it has a way in and a way out.
    EXPECT_FALSE(g.out_edges(n).empty()) << "node " << n;
    EXPECT_FALSE(g.in_edges(n).empty()) << "node " << n;
  }
  EXPECT_EQ(out_total, g.num_edges());
  EXPECT_EQ(in_total, g.num_edges());
}

// The pruning's SCC (strong_components.h) against boost::strong_components on the same
// graphs, edges in the same order: the same component number for every vertex (the
// pruning keeps the first of the largest components by number). Chains with random
// extra edges, like the pruning's clip edges plus transitions; sparse and dense ones.
TEST(MotionGraphTest, StrongComponentsNumberAsBoostDoes) {
  std::mt19937 rng(16);
  for (int trial = 0; trial < 300; ++trial) {
    const int n = 1 + static_cast<int>(rng() % 200);
    const int extra = static_cast<int>(rng() % (trial % 3 == 0 ? 4 * n + 1 : n / 2 + 1));
    std::vector<std::vector<int>> out(n);
    for (int v = 0; v + 1 < n; ++v)
      if (rng() % 8 != 0) out[v].push_back(v + 1);
    for (int e = 0; e < extra; ++e) out[rng() % n].push_back(static_cast<int>(rng() % n));
    boost::adjacency_list<boost::vecS, boost::vecS, boost::directedS> g(n);
    std::vector<int> offsets(n + 1, 0), targets;
    for (int v = 0; v < n; ++v) {
      for (int w : out[v]) {
        boost::add_edge(v, w, g);
        targets.push_back(w);
      }
      offsets[v + 1] = static_cast<int>(targets.size());
    }
    std::vector<int> expected(n), comp;
    const int expected_count = boost::strong_components(g, expected.data());
    ASSERT_EQ(StrongComponents(n, offsets, targets, &comp), expected_count) << "trial " << trial;
    ASSERT_EQ(comp, expected) << "trial " << trial << ", " << n << " vertices";
  }
}

TEST(MotionGraphTest, TwoClipCycleIsKeptAndDeadEndClipIsPruned) {
  auto db = Database(3);
  const int k = 5;
  // A_30 -> B_9 (arrives at B_10), B_40 -> A_9 (arrives at A_10): a cycle A10 -> A30 -> B10 -> B40 -> A10.
  // A_20 -> C_9: C has no way back, so it and the A_20 split point are pruned.
  auto g = MotionGraph::Build(db, {T(0, 30, 1, 9), T(1, 40, 0, 9), T(0, 20, 2, 9)}, K(k));
  ASSERT_TRUE(g.ok()) << g.error().message;
  const MotionGraph& graph = *g.value();
  EXPECT_EQ(graph.num_nodes(), 4);
  EXPECT_EQ(graph.num_edges(), 4);
  ASSERT_EQ(graph.transitions().size(), 2u);
  EXPECT_EQ(graph.FindNode(0, 10), 0);
  EXPECT_EQ(graph.FindNode(0, 30), 1);
  EXPECT_EQ(graph.FindNode(1, 10), 2);
  EXPECT_EQ(graph.FindNode(1, 40), 3);
  EXPECT_EQ(graph.FindNode(0, 20), -1);
  EXPECT_EQ(graph.FindNode(2, 10), -1);
  const GraphStats& st = graph.stats();
  EXPECT_EQ(st.clips_in, 3);
  EXPECT_EQ(st.frames_in, 180);
  EXPECT_EQ(st.candidate_transitions, 3);
  EXPECT_EQ(st.transitions, 2);
  EXPECT_EQ(st.clips_kept, 2);
  EXPECT_EQ(st.frames_kept, (30 - 10) + (40 - 10));
  EXPECT_DOUBLE_EQ(st.scc_share, 50.0 / 180.0);
  for (int e = 0; e < graph.num_edges(); ++e) EXPECT_NE(graph.edge(e).clip, 2);
  ExpectCsrConsistent(graph);
}

TEST(MotionGraphTest, NoCycleIsUnsatisfiableAndSuggestsLargerThreshold) {
  auto db = Database(2);
  auto g = MotionGraph::Build(db, {T(0, 30, 1, 9)}, K(5));
  ASSERT_FALSE(g.ok());
  EXPECT_EQ(g.error().code, ErrorCode::kUnsatisfiable);
  EXPECT_NE(g.error().message.find("larger threshold"), std::string::npos) << g.error().message;
  auto none = MotionGraph::Build(db, {}, K(5));
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.error().code, ErrorCode::kUnsatisfiable);
}

TEST(MotionGraphTest, LargestComponentWins) {
  auto db = Database(4, 80);
  // Cycle 1: A <-> B over 20 + 20 frames; cycle 2: C <-> D over 50 + 50 frames.
  auto g = MotionGraph::Build(db,
                              {T(0, 30, 1, 9), T(1, 30, 0, 9), T(2, 60, 3, 9), T(3, 60, 2, 9)}, K(5));
  ASSERT_TRUE(g.ok()) << g.error().message;
  const MotionGraph& graph = *g.value();
  ASSERT_EQ(graph.transitions().size(), 2u);
  for (const Transition& t : graph.transitions()) {
    EXPECT_GE(t.from_clip, 2);
    EXPECT_GE(t.to_clip, 2);
  }
  EXPECT_EQ(graph.stats().frames_kept, 100);
  EXPECT_EQ(graph.stats().clips_kept, 2);
  ExpectCsrConsistent(graph);
}

TEST(MotionGraphTest, SelfLoopWithinOneClip) {
  auto db = Database(1, 100);
  auto g = MotionGraph::Build(db, {T(0, 60, 0, 19)}, K(10));
  ASSERT_TRUE(g.ok()) << g.error().message;
  const MotionGraph& graph = *g.value();
  ASSERT_EQ(graph.num_nodes(), 2);
  ASSERT_EQ(graph.num_edges(), 2);
  EXPECT_EQ(graph.node(0).frame, 20);
  EXPECT_EQ(graph.node(1).frame, 60);
  EXPECT_EQ(graph.default_start_node(), 0);
  EXPECT_EQ(graph.NodeAtOrBefore(0, 45), 0);
  EXPECT_EQ(graph.NodeAtOrBefore(0, 60), 1);
  EXPECT_EQ(graph.NodeAtOrBefore(0, 19), -1);
  ExpectCsrConsistent(graph);
}

TEST(MotionGraphTest, EdgeFramesSamplesAndLengths) {
  auto db = Database(2);
  const int k = 6;
  auto g = MotionGraph::Build(db, {T(0, 30, 1, 9), T(1, 40, 0, 9)}, K(k));
  ASSERT_TRUE(g.ok()) << g.error().message;
  const MotionGraph& graph = *g.value();
  int clip_edges = 0, transition_edges = 0;
  for (int e = 0; e < graph.num_edges(); ++e) {
    const Edge& ed = graph.edge(e);
    const auto s = graph.samples(ed);
    ASSERT_EQ(static_cast<int>(s.size()), ed.num_frames);
    const auto& floor = db->floor[ed.clip];
    if (ed.kind == EdgeKind::kClip) {
      ++clip_edges;
      EXPECT_EQ(graph.node(ed.source).clip, ed.clip);
      EXPECT_EQ(graph.node(ed.source).frame, ed.begin);
      EXPECT_EQ(graph.node(ed.target).frame, ed.end);
      EXPECT_EQ(ed.num_frames, ed.end - ed.begin);
      EXPECT_EQ(ed.cost, 0.f);
      double len = 0;
      for (int f = ed.begin; f < ed.end; ++f) {
        EXPECT_EQ(s[f - ed.begin].position, floor.position[f]);
        EXPECT_EQ(s[f - ed.begin].heading, floor.heading[f]);
        len += (floor.position[f + 1] - floor.position[f]).norm();
      }
      EXPECT_NEAR(ed.length, len, 1e-9);
      EXPECT_EQ(graph.next_sample(e).position, floor.position[ed.end]);
      // The synthetic walk moves ~1 unit per frame along +Z.
      EXPECT_GT(ed.length, 0.9 * ed.num_frames);
    } else {
      ++transition_edges;
      const Transition& t = graph.transitions()[ed.transition];
      EXPECT_EQ(ed.num_frames, k);
      EXPECT_EQ(ed.begin, t.from_frame);
      EXPECT_EQ(ed.end, t.from_frame + k);
      EXPECT_EQ(ed.cost, t.cost);
      EXPECT_EQ(ed.frame_change.theta, t.align.theta);
      EXPECT_EQ(graph.node(ed.source).clip, t.from_clip);
      EXPECT_EQ(graph.node(ed.source).frame, t.from_frame);
      EXPECT_EQ(graph.node(ed.target).clip, t.to_clip);
      EXPECT_EQ(graph.node(ed.target).frame, t.to_frame + 1);
      // First blended frame is almost all A (alpha(0) ~ 1), last almost all align(B).
      const Eigen::Vector2d a0 = floor.position[t.from_frame];
      EXPECT_LT((s[0].position - a0).norm(), 0.2 * (core::ApplyXZ(t.align, db->floor[t.to_clip].position[t.to_frame - k + 1]) - a0).norm() + 1e-9);
      const Eigen::Vector2d b_next = core::ApplyXZ(t.align, db->floor[t.to_clip].position[t.to_frame + 1]);
      EXPECT_LT((graph.next_sample(e).position - b_next).norm(), 1e-9);
      double len = 0;
      for (int p = 0; p < k; ++p)
        len += ((p + 1 < k ? s[p + 1].position : graph.next_sample(e).position) - s[p].position).norm();
      EXPECT_NEAR(ed.length, len, 1e-9);
    }
  }
  EXPECT_EQ(clip_edges, 2);
  EXPECT_EQ(transition_edges, 2);
}

TEST(MotionGraphTest, RejectsOutOfRangeTransitions) {
  auto db = Database(2);
  struct Case {
    Transition t;
    const char* needle;
  } cases[] = {
      {T(2, 10, 0, 20), "clip index"},
      {T(0, 56, 1, 20), "leaving frame"},     // 56 + 5 > 60
      {T(0, 10, 1, 3), "arriving frame"},     // 3 - 5 + 1 < 0
      {T(0, 10, 1, 59), "arriving frame"},    // 59 + 1 >= 60
      // Extreme frames (from a crafted graph file) must not overflow the window arithmetic.
      {T(0, std::numeric_limits<int>::max(), 1, 20), "leaving frame"},
      {T(0, 10, 1, std::numeric_limits<int>::min()), "arriving frame"},
      {T(0, 10, 1, std::numeric_limits<int>::max()), "arriving frame"},
  };
  for (const Case& c : cases) {
    auto g = MotionGraph::Build(db, {c.t, T(1, 40, 0, 9)}, K(5));
    ASSERT_FALSE(g.ok());
    EXPECT_EQ(g.error().code, ErrorCode::kInvalidArgument);
    EXPECT_NE(g.error().message.find(c.needle), std::string::npos) << g.error().message;
  }
  Transition nan = T(0, 30, 1, 9);
  nan.align.theta = std::nan("");
  auto g = MotionGraph::Build(db, {nan, T(1, 40, 0, 9)}, K(5));
  ASSERT_FALSE(g.ok());
  EXPECT_NE(g.error().message.find("non-finite"), std::string::npos);
  auto bad_k = MotionGraph::Build(db, {T(0, 30, 1, 9), T(1, 40, 0, 9)}, K(0));
  ASSERT_FALSE(bad_k.ok());
  EXPECT_EQ(bad_k.error().code, ErrorCode::kInvalidArgument);
}

TEST(MotionGraphTest, BuildIsDeterministicAndIdempotentOnKeptTransitions) {
  auto db = Database(3);
  std::vector<Transition> ts = {T(0, 30, 1, 9), T(1, 40, 0, 9), T(0, 20, 2, 9), T(2, 30, 1, 19), T(1, 25, 2, 14)};
  auto g1 = MotionGraph::Build(db, ts, K(5));
  ASSERT_TRUE(g1.ok()) << g1.error().message;
  std::reverse(ts.begin(), ts.end());
  auto g2 = MotionGraph::Build(db, ts, K(5));
  ASSERT_TRUE(g2.ok());
  auto g3 = MotionGraph::Build(db, g1.value()->transitions(), K(5));
  ASSERT_TRUE(g3.ok());
  for (const auto* g : {g2.value().get(), g3.value().get()}) {
    ASSERT_EQ(g->num_nodes(), g1.value()->num_nodes());
    ASSERT_EQ(g->num_edges(), g1.value()->num_edges());
    for (int e = 0; e < g->num_edges(); ++e) {
      EXPECT_EQ(g->edge(e).source, g1.value()->edge(e).source);
      EXPECT_EQ(g->edge(e).target, g1.value()->edge(e).target);
      EXPECT_EQ(g->edge(e).length, g1.value()->edge(e).length);
    }
  }
  ExpectCsrConsistent(*g1.value());
}

// The nodes are exactly the kept transitions' ends (leaving frame, arriving frame + 1),
// sorted by clip and frame, and every edge meets them there (the layout's frame -> node
// table, motion_graph.cc). Random transitions from every legal leaving frame to every
// legal arriving one, most of them on cycles.
TEST(MotionGraphTest, NodesAreTheTransitionEndsAndEdgesMeetThem) {
  const int frames = 60, k = 5;
  auto db = Database(4, frames);
  std::mt19937 rng(16);
  std::uniform_int_distribution<int> clip(0, 3), from(0, frames - k), to(k - 1, frames - 2);
  std::vector<Transition> ts;
  for (int i = 0; i < 300; ++i) ts.push_back(T(clip(rng), from(rng), clip(rng), to(rng)));
  auto g = MotionGraph::Build(db, ts, K(k));
  ASSERT_TRUE(g.ok()) << g.error().message;
  const MotionGraph& mg = *g.value();
  std::set<std::pair<int, int>> ends;
  for (const Transition& t : mg.transitions()) {
    ends.insert({t.from_clip, t.from_frame});
    ends.insert({t.to_clip, t.to_frame + 1});
  }
  ASSERT_EQ(mg.num_nodes(), static_cast<int>(ends.size()));
  int n = 0;
  for (const auto& [c, f] : ends) {
    EXPECT_EQ(mg.node(n).clip, c);
    EXPECT_EQ(mg.node(n).frame, f);
    ++n;
  }
  EXPECT_GT(mg.transitions().size(), 200u);
  for (int e = 0; e < mg.num_edges(); ++e) {
    const Edge& ed = mg.edge(e);
    if (ed.kind == EdgeKind::kClip) {
      EXPECT_EQ(ed.target, ed.source + 1);
      continue;
    }
    const Transition& t = mg.transitions()[ed.transition];
    EXPECT_EQ(mg.node(ed.source).clip, t.from_clip);
    EXPECT_EQ(mg.node(ed.source).frame, t.from_frame);
    EXPECT_EQ(mg.node(ed.target).clip, t.to_clip);
    EXPECT_EQ(mg.node(ed.target).frame, t.to_frame + 1);
  }
  ExpectCsrConsistent(mg);
}

}  // namespace
}  // namespace mg::graph
