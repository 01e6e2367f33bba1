#include "graph/walk_renderer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "core/bvh_reader.h"
#include "core/bvh_writer.h"
#include "core/floor_transform.h"
#include "core/kinematics.h"
#include "core/locomotion_generator.h"
#include "core/rotation.h"
#include "core/travel.h"
#include "graph/graph_builder.h"
#include "graph/motion_quality.h"
#include "test_data.h"

namespace mg::graph {
namespace {

constexpr int kWindow = 10;

// A small graph on generated walks (same gait period, 30 fps): transitions between
// every ordered pair of clips at equal gait phase, each aligned at the middle of
// the window (B's floor sample at j - k + 1 + k/2 mapped onto A's at i + k/2).
MotionGraphPtr MakeGraph(std::vector<core::Motion> clips) {
  auto db = std::make_shared<MotionDatabase>();
  db->skeleton = clips[0].skeleton_ptr();
  db->frame_time = clips[0].frame_time();
  db->clips = std::move(clips);
  EXPECT_TRUE(db->Finalize().ok());
  const int period = static_cast<int>(std::lround(1.0 / db->frame_time));  // gait period 1 s
  std::vector<Transition> ts;
  for (int a = 0; a < db->num_clips(); ++a)
    for (int b = 0; b < db->num_clips(); ++b) {
      if (a == b) continue;
      for (int i = 15 + 7 * a; i + kWindow <= db->clips[a].num_frames(); i += 40) {
        for (int b0 = i % period; b0 + kWindow < db->clips[b].num_frames(); b0 += period) {
          if (b0 < 10 + 3 * b) continue;
          const int j = b0 + kWindow - 1;
          Transition t;
          t.from_clip = a;
          t.from_frame = i;
          t.to_clip = b;
          t.to_frame = j;
          t.cost = 0.1f;
          const auto& fa = db->floor[a];
          const auto& fb = db->floor[b];
          const int mb = b0 + kWindow / 2, ma = i + kWindow / 2;
          t.align = core::AlignFloor(fb.position[mb], fb.heading[mb], fa.position[ma], fa.heading[ma]);
          ts.push_back(t);
          break;
        }
      }
    }
  GraphAssemblyOptions opt;
  opt.window_frames = kWindow;
  auto g = MotionGraph::Build(db, ts, opt);
  EXPECT_TRUE(g.ok()) << (g.ok() ? "" : g.error().message);
  return g.value();
}

// A walk of `steps` edges from the default start, taking a transition whenever
// `step % every == 0` and one leaves the node, else the clip edge.
Walk MakeWalk(const MotionGraph& g, int steps, int every, core::FloorTransform start = {}) {
  Walk w;
  w.start_node = g.default_start_node();
  w.start = start;
  int at = w.start_node;
  for (int s = 0; s < steps; ++s) {
    int clip_edge = -1, trans_edge = -1;
    for (int e : g.out_edges(at)) {
      if (g.edge(e).kind == EdgeKind::kClip && clip_edge < 0) clip_edge = e;
      if (g.edge(e).kind == EdgeKind::kTransition && trans_edge < 0) trans_edge = e;
    }
    int e = (s % every == 0 && trans_edge >= 0) || clip_edge < 0 ? trans_edge : clip_edge;
    w.edges.push_back(e);
    at = g.edge(e).target;
  }
  return w;
}

int CountTransitions(const MotionGraph& g, const Walk& w) {
  int n = 0;
  for (int e : w.edges) n += g.edge(e).kind == EdgeKind::kTransition;
  return n;
}

std::vector<core::Motion> GeneratedClips() {
  core::LocomotionOptions o;
  o.fps = 30;
  return {core::GenerateWalk({"walk_straight", 0.0, false, 4.0}, o), core::GenerateWalk({"walk_left_30", 30.0, false, 4.0}, o),
          core::GenerateWalk({"walk_right_15", -15.0, false, 4.0}, o)};
}

// The same clip under an extra static reference root, with 6 channels on every
// joint (the layout of some studios' files: ROOT never moves, the hips carry the
// travel).
core::Motion Reparent(const core::Motion& m) {
  using core::Channel;
  const core::Skeleton& sk = m.skeleton();
  const std::vector<Channel> six = {Channel::kXposition, Channel::kYposition, Channel::kZposition,
                                    Channel::kZrotation, Channel::kXrotation, Channel::kYrotation};
  std::vector<core::Joint> joints;
  core::Joint ref;
  ref.name = "Reference";
  ref.channels = six;
  joints.push_back(ref);
  for (int j = 0; j < sk.num_joints(); ++j) {
    core::Joint jt = sk.joint(j);
    jt.parent = sk.parent(j) + 1;
    std::vector<Channel> ch = {Channel::kXposition, Channel::kYposition, Channel::kZposition};
    for (Channel c : jt.channels)
      if (core::IsRotation(c)) ch.push_back(c);
    if (ch.size() == 3) ch.insert(ch.end(), six.begin() + 3, six.end());
    jt.channels = ch;
    joints.push_back(jt);
  }
  auto created = core::Skeleton::Create(joints);
  EXPECT_TRUE(created.ok()) << (created.ok() ? "" : created.error().message);
  auto skel = std::make_shared<const core::Skeleton>(std::move(created).value());
  core::Motion out(skel, m.frame_time(), m.num_frames());
  out.set_name(m.name());
  for (int f = 0; f < m.num_frames(); ++f) {
    out.rotation(f, 0) = Eigen::Quaterniond::Identity();
    out.translation(f, skel->translation_slot(0)) = Eigen::Vector3d::Zero();
    for (int j = 0; j < sk.num_joints(); ++j) {
      out.rotation(f, j + 1) = m.rotation(f, j);
      out.translation(f, skel->translation_slot(j + 1)) = m.LocalTranslation(f, j);
    }
  }
  return out;
}

double MaxPositionDifference(const core::Motion& a, const core::Motion& b, int joint_shift_b = 0) {
  const auto pa = core::GlobalPositions(a);
  const auto pb = core::GlobalPositions(b);
  double worst = 0;
  for (int f = 0; f < a.num_frames(); ++f)
    for (int j = 0; j < a.num_joints(); ++j)
      worst = std::max(worst, (pa[static_cast<size_t>(f) * a.num_joints() + j] -
                               pb[static_cast<size_t>(f) * b.num_joints() + j + joint_shift_b])
                                  .norm());
  return worst;
}

class WalkRendererTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { graph_ = new MotionGraphPtr(MakeGraph(GeneratedClips())); }
  static void TearDownTestSuite() {
    delete graph_;
    graph_ = nullptr;
  }
  static const MotionGraph& graph() { return **graph_; }
  static MotionGraphPtr* graph_;
};
MotionGraphPtr* WalkRendererTest::graph_ = nullptr;

TEST_F(WalkRendererTest, FloorTrajectoryEqualsWalkSamples) {
  const MotionGraph& g = graph();
  ASSERT_GT(g.stats().transitions, 2);
  const Walk w = MakeWalk(g, 24, 2, core::FloorTransform{0.7, 35.0, -12.0});
  ASSERT_GE(CountTransitions(g, w), 4);
  RenderOptions o;
  o.foot_cleanup = false;
  auto r = RenderWalk(g, w, o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  const std::vector<FloorSample> expected = WalkFloorSamples(g, w);
  ASSERT_EQ(r->num_frames(), static_cast<int>(expected.size()));
  const core::FloorTrajectory got = core::ComputeFloorTrajectory(*r, g.database().travel);
  const double L = g.database().skeleton->CharacteristicLength();
  double worst_pos = 0, worst_heading = 0;
  for (size_t f = 0; f < expected.size(); ++f) {
    worst_pos = std::max(worst_pos, (got.position[f] - expected[f].position).norm());
    worst_heading = std::max(worst_heading, std::abs(core::WrapAngle(got.heading[f] - expected[f].heading)));
  }
  EXPECT_LT(worst_pos, 1e-9 * L);
  EXPECT_LT(worst_heading, 1e-9);
  // Same skeleton object, graph frame rate.
  EXPECT_EQ(r->skeleton_ptr(), g.database().skeleton);
  EXPECT_DOUBLE_EQ(r->frame_time(), g.database().frame_time);
}

TEST_F(WalkRendererTest, FootCleanupKeepsTheFloorTrajectory) {
  // Cleanup changes legs (and at most lowers the carrier), never the travel path.
  const MotionGraph& g = graph();
  const Walk w = MakeWalk(g, 16, 2);
  auto r = RenderWalkDetailed(g, w, RenderOptions{});
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_GT(r->cleanup.phases, 0);
  EXPECT_EQ(r->cleanup.feet, 2);
  const std::vector<FloorSample> expected = WalkFloorSamples(g, w);
  const core::FloorTrajectory got = core::ComputeFloorTrajectory(r->motion, g.database().travel);
  double worst = 0;
  for (size_t f = 0; f < expected.size(); ++f) worst = std::max(worst, (got.position[f] - expected[f].position).norm());
  EXPECT_LT(worst, 1e-9 * g.database().skeleton->CharacteristicLength());
}

TEST_F(WalkRendererTest, ClipFramesAreTheSourcePosesPlaced) {
  // A clip edge reproduces the source frames moved by W; the last blended frame of a
  // transition is exactly B_j placed by W o align (alpha(k - 1) = 0).
  const MotionGraph& g = graph();
  const Walk w = MakeWalk(g, 6, 2, core::FloorTransform{-1.1, 3.0, 4.0});
  RenderOptions o;
  o.foot_cleanup = false;
  auto r = RenderWalkDetailed(g, w, o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  std::vector<core::FloorTransform> W;
  WalkFloorSamples(g, w, &W);
  const MotionDatabase& db = g.database();
  const double L = db.skeleton->CharacteristicLength();
  int out_frame = 0;
  int checked_clip = 0, checked_seam = 0;
  for (size_t n = 0; n < w.edges.size(); ++n) {
    const Edge& e = g.edge(w.edges[n]);
    core::Motion expected;
    int first = 0;
    if (e.kind == EdgeKind::kClip) {
      expected = db.clips[e.clip].Slice(e.begin, e.end);
      ASSERT_TRUE(core::ApplyFloorTransform(expected, W[n]).ok());
      ++checked_clip;
    } else {
      const Transition& t = g.transitions()[e.transition];
      expected = db.clips[t.to_clip].Slice(t.to_frame, t.to_frame + 1);
      ASSERT_TRUE(core::ApplyFloorTransform(expected, core::Compose(W[n], t.align)).ok());
      first = e.num_frames - 1;
      ++checked_seam;
    }
    const core::Motion got = r->motion.Slice(out_frame + first, out_frame + e.num_frames);
    EXPECT_LT(MaxPositionDifference(got, expected), 1e-9 * L) << "edge " << n;
    out_frame += e.num_frames;
  }
  EXPECT_GT(checked_clip, 0);
  EXPECT_GT(checked_seam, 0);
}

TEST_F(WalkRendererTest, NoPopsOverTransitions) {
  const MotionGraph& g = graph();
  const Walk w = MakeWalk(g, 30, 2);
  ASSERT_GE(CountTransitions(g, w), 5);
  std::vector<const core::Motion*> sources;
  for (const auto& c : g.database().clips) sources.push_back(&c);
  const Acceleration src_acc = MeasureJointAcceleration(sources);
  const FloorJump src_jump = MeasureFloorJump(sources, g.database().travel);
  for (bool cleanup : {false, true}) {
    RenderOptions o;
    o.foot_cleanup = cleanup;
    auto r = RenderWalk(g, w, o);
    ASSERT_TRUE(r.ok()) << r.error().message;
    const Acceleration acc = MeasureJointAcceleration(*r);
    const FloorJump jump = MeasureFloorJump({&*r}, g.database().travel);
    // Clip frames are the source frames moved rigidly, so the sources' own peak
    // may reappear (to rounding); blends and IK must not add a higher one.
    EXPECT_LE(acc.max, src_acc.max * (1 + 1e-9)) << "cleanup " << cleanup << ": frame " << acc.max_frame << " joint "
                                                 << acc.max_joint;
    // The floor path of a blend is the graph's (positions lerped with a moving
    // weight), whose step can exceed both sources' by alpha'(p) times the
    // alignment residual of the window: a few percent here, where a pop would
    // be several normal steps.
    EXPECT_LE(jump.max, src_jump.max * 1.02) << "cleanup " << cleanup << ": frame " << jump.max_frame;
  }
}

TEST_F(WalkRendererTest, StaticRootLayoutRendersLikeTheUsualOne) {
  const MotionGraph& g = graph();
  std::vector<core::Motion> re;
  for (const auto& c : g.database().clips) re.push_back(Reparent(c));
  auto db2 = std::make_shared<MotionDatabase>();
  db2->skeleton = re[0].skeleton_ptr();
  db2->frame_time = re[0].frame_time();
  db2->clips = re;
  ASSERT_TRUE(db2->Finalize().ok());
  EXPECT_EQ(db2->travel.joint, g.database().travel.joint + 1);  // the hips, not the static root
  GraphAssemblyOptions opt;
  opt.window_frames = g.window_frames();
  auto g2 = MotionGraph::Build(db2, g.transitions(), opt);
  ASSERT_TRUE(g2.ok()) << g2.error().message;
  ASSERT_EQ((*g2)->num_edges(), g.num_edges());
  const Walk w = MakeWalk(g, 20, 2, core::FloorTransform{2.0, -20.0, 7.0});
  const double L = g.database().skeleton->CharacteristicLength();
  for (bool cleanup : {false, true}) {
    RenderOptions o;
    o.foot_cleanup = cleanup;
    auto a = RenderWalk(g, w, o);
    auto b = RenderWalk(**g2, w, o);
    ASSERT_TRUE(a.ok()) << a.error().message;
    ASSERT_TRUE(b.ok()) << b.error().message;
    ASSERT_EQ(a->num_frames(), b->num_frames());
    EXPECT_EQ(b->skeleton_ptr(), db2->skeleton);
    EXPECT_LT(MaxPositionDifference(*a, *b, 1), 1e-9 * L) << "cleanup " << cleanup;
  }
}

TEST_F(WalkRendererTest, RoundTripsThroughBvh) {
  const MotionGraph& g = graph();
  const Walk w = MakeWalk(g, 12, 2, core::FloorTransform{0.3, 10, 10});
  auto r = RenderWalk(g, w, RenderOptions{});
  ASSERT_TRUE(r.ok()) << r.error().message;
  const std::string text = core::FormatBvh(*r);
  auto back = core::ParseBvh(text, "synth.bvh");
  ASSERT_TRUE(back.ok()) << back.error().message;
  ASSERT_EQ(back->num_frames(), r->num_frames());
  EXPECT_NEAR(back->frame_time(), r->frame_time(), 1e-9);
  EXPECT_LT(MaxPositionDifference(*back, *r), 1e-4 * g.database().skeleton->CharacteristicLength());
}

TEST_F(WalkRendererTest, ResamplesToTheRequestedRate) {
  const MotionGraph& g = graph();
  const Walk w = MakeWalk(g, 10, 2);
  RenderOptions base;
  base.foot_cleanup = false;
  auto at_graph = RenderWalk(g, w, base);
  RenderOptions o = base;
  o.fps = 60;
  auto at_60 = RenderWalk(g, w, o);
  ASSERT_TRUE(at_graph.ok() && at_60.ok());
  EXPECT_NEAR(at_60->frame_time(), 1.0 / 60, 1e-12);
  EXPECT_NEAR(at_60->duration(), at_graph->duration(), 0.5 / 60);
  // Every other frame at 60 fps is a graph-rate frame.
  const auto p60 = core::GlobalPositions(*at_60);
  const auto p30 = core::GlobalPositions(*at_graph);
  const int nj = at_graph->num_joints();
  for (int f = 0; f < at_graph->num_frames(); f += 7)
    EXPECT_LT((p60[static_cast<size_t>(2 * f) * nj + 3] - p30[static_cast<size_t>(f) * nj + 3]).norm(), 1e-9);
}

TEST_F(WalkRendererTest, MaxFramesCuts) {
  const MotionGraph& g = graph();
  const Walk w = MakeWalk(g, 10, 2);
  RenderOptions o;
  o.max_frames = 37;
  auto r = RenderWalkDetailed(g, w, o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->motion.num_frames(), 37);
  EXPECT_EQ(r->origins.size(), 37u);
  o.max_frames = 0;
  auto empty = RenderWalk(g, w, o);
  ASSERT_TRUE(empty.ok());
  EXPECT_EQ(empty->num_frames(), 0);
}

TEST_F(WalkRendererTest, OriginsAndCarriedContacts) {
  const MotionGraph& g = graph();
  const Walk w = MakeWalk(g, 8, 2);
  auto r = RenderWalkDetailed(g, w, RenderOptions{});
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(static_cast<int>(r->origins.size()), r->motion.num_frames());
  ASSERT_EQ(r->contacts.num_frames, r->motion.num_frames());
  int blended = 0;
  for (const FrameOrigin& o : r->origins) {
    if (o.clip_b >= 0) {
      ++blended;
      EXPECT_GT(o.weight_b, 0.0);
      EXPECT_LE(o.weight_b, 1.0);
    }
  }
  EXPECT_EQ(blended, CountTransitions(g, w) * g.window_frames());
  // The generated walk has both feet planted ~60% of the time.
  EXPECT_GT(r->contacts.ContactShare(0), 0.3);
  EXPECT_GT(r->contacts.ContactShare(1), 0.3);
}

TEST_F(WalkRendererTest, RejectsBadInput) {
  const MotionGraph& g = graph();
  Walk bad = MakeWalk(g, 4, 2);
  bad.edges.push_back(bad.edges.front());  // not connected
  auto r = RenderWalk(g, bad, RenderOptions{});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("walk: step"), std::string::npos) << r.error().message;
  const Walk ok = MakeWalk(g, 4, 2);
  RenderOptions o;
  o.fps = -1;
  auto r2 = RenderWalk(g, ok, o);
  ASSERT_FALSE(r2.ok());
  EXPECT_EQ(r2.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(r2.error().message.find("fps"), std::string::npos);
  o.fps = std::nan("");
  EXPECT_FALSE(RenderWalk(g, ok, o).ok());
  o = RenderOptions{};
  o.max_frames = -2;
  auto r3 = RenderWalk(g, ok, o);
  ASSERT_FALSE(r3.ok());
  EXPECT_NE(r3.error().message.find("max_frames"), std::string::npos);
  // An empty walk renders an empty clip.
  Walk none;
  none.start_node = 0;
  auto r4 = RenderWalk(g, none, RenderOptions{});
  ASSERT_TRUE(r4.ok());
  EXPECT_EQ(r4->num_frames(), 0);
}

// Real clips: a graph on six CMU walks (default build parameters), walks that take
// a transition at every other node.
class CmuWalkRender : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    std::vector<std::filesystem::path> files;
    for (const char* n : {"07_01", "07_02", "07_03", "07_04", "07_05", "07_06"}) {
      const auto p = test::DataDir() / "cmu" / (std::string(n) + ".bvh");
      if (std::filesystem::exists(p)) files.push_back(p);
    }
    if (files.size() < 6) return;
    auto out = BuildGraphFromFiles(files, BuildParams{});
    if (out.ok()) graph_ = new MotionGraphPtr(out->graph);
    else error_ = new std::string(out.error().message);
  }
  static void TearDownTestSuite() {
    delete graph_;
    delete error_;
    graph_ = nullptr;
    error_ = nullptr;
  }
  void SetUp() override {
    if (error_) FAIL() << *error_;
    if (!graph_) MOGRAPH_DATA_MISSING() << "cmu walks not found under " << test::DataDir();
  }
  static const MotionGraph& graph() { return **graph_; }
  static MotionGraphPtr* graph_;
  static std::string* error_;
};
MotionGraphPtr* CmuWalkRender::graph_ = nullptr;
std::string* CmuWalkRender::error_ = nullptr;

TEST_F(CmuWalkRender, TrajectoryJumpsAccelerationSkateAndBvh) {
  const MotionGraph& g = graph();
  const MotionDatabase& db = g.database();
  const Walk w = MakeWalk(g, 40, 2, core::FloorTransform{1.0, 50.0, -20.0});
  ASSERT_GE(CountTransitions(g, w), 8);
  RenderOptions raw;
  raw.foot_cleanup = false;
  auto plain = RenderWalk(g, w, raw);
  ASSERT_TRUE(plain.ok()) << plain.error().message;
  // The travel joint follows the walk's floor samples exactly.
  const std::vector<FloorSample> expected = WalkFloorSamples(g, w);
  const core::FloorTrajectory got = core::ComputeFloorTrajectory(*plain, db.travel);
  ASSERT_EQ(got.position.size(), expected.size());
  double worst = 0;
  for (size_t f = 0; f < expected.size(); ++f) worst = std::max(worst, (got.position[f] - expected[f].position).norm());
  EXPECT_LT(worst, 1e-9 * db.skeleton->CharacteristicLength());

  auto cleaned = RenderWalkDetailed(g, w, RenderOptions{});
  ASSERT_TRUE(cleaned.ok()) << cleaned.error().message;
  const core::Motion& out = cleaned->motion;
  std::vector<const core::Motion*> sources;
  for (const auto& c : db.clips) sources.push_back(&c);
  const FloorJump src_jump = MeasureFloorJump(sources, db.travel);
  const Acceleration src_acc = MeasureJointAcceleration(sources);
  const FootSkate src_skate = MeasureFootSkate(sources);
  for (const core::Motion* m : std::vector<const core::Motion*>{&*plain, &out}) {
    EXPECT_LE(MeasureFloorJump({m}, db.travel).max, src_jump.max * 1.02);
    const Acceleration acc = MeasureJointAcceleration(*m);
    EXPECT_LE(acc.max, src_acc.max) << "frame " << acc.max_frame << " joint " << acc.max_joint;
  }
  // Cleanup holds the feet the sources plant: the output skates less than without
  // it and no more than the sources themselves.
  const FootSkate skate_plain = MeasureFootSkate(*plain), skate = MeasureFootSkate(out);
  EXPECT_LT(skate.mean, skate_plain.mean);
  EXPECT_LE(skate.mean, src_skate.mean) << "plain " << skate_plain.mean;
  EXPECT_GE(cleaned->cleanup.phases, 10);
  // BVH round trip, same channel layout.
  auto back = core::ParseBvh(core::FormatBvh(out), "synth.bvh");
  ASSERT_TRUE(back.ok()) << back.error().message;
  ASSERT_EQ(back->num_frames(), out.num_frames());
  EXPECT_LT(MaxPositionDifference(*back, out), 1e-4 * db.skeleton->CharacteristicLength());
  for (int j = 0; j < out.num_joints(); ++j) EXPECT_EQ(back->skeleton().joint(j).channels, out.skeleton().joint(j).channels);
}

}  // namespace
}  // namespace mg::graph
