// The graph frame nearest a given pose (graph/pose_match.h), and pose
// constraints given as a pose in a synthesis (graph/synthesis.h).
#include "graph/pose_match.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <atomic>
#include <cmath>
#include <memory>
#include <string>

#include "generated_graph.h"
#include "graph/synthesis.h"

namespace mg::graph {
namespace {

const MotionGraph& G() { return *test::GeneratedGraph(); }

// A kept frame of the graph: the middle of its longest clip edge.
void KeptFrame(int* clip, int* frame) {
  int best = -1;
  for (int e = 0; e < G().num_edges(); ++e) {
    const Edge& ed = G().edge(e);
    if (ed.kind == EdgeKind::kClip && (best < 0 || ed.num_frames > G().edge(best).num_frames)) best = e;
  }
  ASSERT_GE(best, 0);
  *clip = G().edge(best).clip;
  *frame = (G().edge(best).begin + G().edge(best).end) / 2;
}

// Frame f of clip c as a one-frame motion, its root turned about Y by `yaw` and
// moved on the floor by (dx, dz): the same pose placed elsewhere.
std::shared_ptr<core::Motion> PlacedPose(int c, int f, double yaw, double dx, double dz) {
  auto m = std::make_shared<core::Motion>(G().database().clips[c].Slice(f, f + 1));
  const Eigen::Quaterniond q(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()));
  m->rotation(0, 0) = q * m->rotation(0, 0);
  const int slot = m->skeleton().translation_slot(0);
  if (slot >= 0) m->translation(0, slot) = q * m->translation(0, slot) + Eigen::Vector3d(dx, 0, dz);
  return m;
}

TEST(PoseMatchTest, FindsTheFrameAPoseWasTakenFromWhereverItStands) {
  ASSERT_NE(test::GeneratedGraph(), nullptr);
  int c = -1, f = -1;
  KeptFrame(&c, &f);
  const double bl = G().database().skeleton->CharacteristicLength();
  for (double yaw : {0.0, 1.0, -2.5}) {
    SCOPED_TRACE(yaw);
    auto pose = PlacedPose(c, f, yaw, 3 * bl, -7 * bl);
    auto m = NearestKeptFrame(G(), *pose, 0);
    ASSERT_TRUE(m.ok()) << m.error().message;
    EXPECT_EQ(m->clip, c);
    EXPECT_EQ(m->frame, f);
    EXPECT_LT(m->cost, 1e-6);
  }
  // A pose between two frames of the clip (its neighbour's root height changed)
  // still lands on that clip, at a cost > 0.
  auto pose = PlacedPose(c, f, 0.5, 0, 0);
  const int slot = pose->skeleton().translation_slot(0);
  ASSERT_GE(slot, 0);
  pose->translation(0, slot).y() += 0.05 * bl;
  auto m = NearestKeptFrame(G(), *pose, 0);
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_GT(m->cost, 0.0);
  EXPECT_LT(m->cost, 0.06);
}

TEST(PoseMatchTest, RejectsAnotherSkeletonAndFramesOutside) {
  ASSERT_NE(test::GeneratedGraph(), nullptr);
  int c = -1, f = -1;
  KeptFrame(&c, &f);
  auto pose = PlacedPose(c, f, 0, 0, 0);
  auto out = NearestKeptFrame(G(), *pose, 1);
  ASSERT_FALSE(out.ok());
  EXPECT_NE(out.error().message.find("frame 1 outside"), std::string::npos) << out.error().message;
  // Another skeleton: the generated set's joints renamed.
  std::vector<core::Joint> joints;
  for (int j = 0; j < pose->skeleton().num_joints(); ++j) joints.push_back(pose->skeleton().joint(j));
  joints[1].name = "Elsewhere";
  auto sk = core::Skeleton::Create(joints);
  ASSERT_TRUE(sk.ok()) << sk.error().message;
  core::Motion other(std::make_shared<const core::Skeleton>(std::move(sk.value())), pose->frame_time(), 1);
  auto bad = NearestKeptFrame(G(), other, 0);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(bad.error().message.find("joint 1 is 'Elsewhere'"), std::string::npos) << bad.error().message;
}

// Pose matching compares the pose with every kept frame of the database: it polls
// the cancel flag (a server stopping, a request past its deadline), and a
// synthesis hands its flag to it (the error names the pose constraint).
TEST(PoseMatchTest, StopsWhenCancelled) {
  ASSERT_NE(test::GeneratedGraph(), nullptr);
  int c = -1, f = -1;
  KeptFrame(&c, &f);
  auto pose = PlacedPose(c, f, 0.5, 10, 20);
  std::atomic<bool> cancel{false};
  auto ok = NearestKeptFrame(G(), *pose, 0, &cancel);
  ASSERT_TRUE(ok.ok()) << ok.error().message;
  EXPECT_EQ(ok->clip, c);
  cancel.store(true);
  auto stopped = NearestKeptFrame(G(), *pose, 0, &cancel);
  ASSERT_FALSE(stopped.ok());
  EXPECT_EQ(stopped.error().code, ErrorCode::kCancelled);
  EXPECT_EQ(stopped.error().message, "cancelled");

  SynthesisRequest r;
  r.duration_s = 6;
  PoseConstraint pc;
  pc.pose = pose;
  pc.time_s = 3.0;
  pc.tolerance_s = 1.0;
  r.poses.push_back(pc);
  SynthesisOptions so;
  so.render = false;
  auto res = Synthesize(G(), r, so, &cancel);
  ASSERT_FALSE(res.ok());
  EXPECT_EQ(res.error().code, ErrorCode::kCancelled);
  EXPECT_EQ(res.error().message, "constraints.poses[0].bvh: cancelled");  // the request field that carried the pose
}

// A pose constraint given as a pose: the walk passes through the frame it was
// taken from, at the time asked, and the report names the match.
TEST(PoseMatchTest, SynthesisPassesThroughTheNearestFrame) {
  ASSERT_NE(test::GeneratedGraph(), nullptr);
  int c = -1, f = -1;
  KeptFrame(&c, &f);
  SynthesisRequest r;
  r.duration_s = 9;
  PoseConstraint pc;
  pc.pose = PlacedPose(c, f, 2.0, 100, 50);
  pc.time_s = 5.0;
  pc.tolerance_s = 1.5;
  r.poses.push_back(pc);
  ASSERT_TRUE(ValidateRequest(G(), r).ok());
  SynthesisOptions so;
  so.render = false;
  auto res = Synthesize(G(), r, so);
  ASSERT_TRUE(res.ok()) << res.error().message;
  bool seen = false;
  for (const auto& ce : res->report.constraints)
    if (ce.kind == ConstraintKind::kPose) {
      seen = true;
      EXPECT_TRUE(ce.satisfied) << ce.detail;
      const std::string want = "nearest graph frame to the given pose: clip '" + G().database().sources[c].name +
                               "' frame " + std::to_string(f);
      EXPECT_NE(ce.detail.find(want), std::string::npos) << ce.detail;
    }
  EXPECT_TRUE(seen);
  // The walk plays (c, f) inside the window.
  int at = 0;
  bool played = false;
  for (int e : res->walk.edges) {
    const Edge& ed = G().edge(e);
    if (ed.kind == EdgeKind::kClip && ed.clip == c && f >= ed.begin && f < ed.end) {
      const double t = (at + f - ed.begin) * G().database().frame_time;
      played = played || std::abs(t - 5.0) <= 1.5 + 1e-9;
    }
    at += ed.num_frames;
  }
  EXPECT_TRUE(played);
  // A frame outside the pose motion is refused, naming the field.
  r.poses[0].pose_frame = 3;
  const Status st = ValidateRequest(G(), r);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().message.find("constraints.poses[0].bvh: frame 3 outside"), std::string::npos) << st.error().message;
}

}  // namespace
}  // namespace mg::graph
