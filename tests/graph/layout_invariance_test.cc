// The same motion in another BVH layout gives the same graph and the same walk (issue
// 10): the generated set as generated, and re-expressed with the world turned Z-up, a
// static ROOT above the hips and bones along local X (world positions unchanged). The
// variant's graph must have the same transitions, nodes, edges and SCC; a path given in
// the variant's own floor coordinates must give the same walk, written back in the
// variant's layout (static root kept, Z up).
#include <gtest/gtest.h>

#include <cmath>

#include "core/bvh_reader.h"
#include "core/bvh_writer.h"
#include "core/kinematics.h"
#include "core/locomotion_generator.h"
#include "core/relayout.h"
#include "graph/build_stages.h"
#include "graph/graph_builder.h"
#include "graph/graph_file.h"
#include "graph/synthesis.h"
#include "tests/core/layout_variants.h"
#include "tests/path_suite.h"
#include "tests/test_data.h"

namespace mg::graph {
namespace {

// Y-up world -> the variant's Z-up world.
const Eigen::Quaterniond kToZUp(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()));

std::vector<core::Motion> Variant(const std::vector<core::Motion>& clips) {
  std::vector<core::Motion> out;
  for (const core::Motion& m : clips) {
    core::Motion v = test::WithStaticRoot(test::BoneX(test::RotateWorld(m, kToZUp)));
    v.set_name(m.name());
    out.push_back(std::move(v));
  }
  return out;
}

struct Built {
  BuildOutput out;
  bool ok = false;
};

Built Build(std::vector<core::Motion> clips) {
  Built b;
  auto r = BuildGraph(std::move(clips), {}, BuildParams{});
  EXPECT_TRUE(r.ok()) << r.error().message;
  if (r.ok()) {
    b.out = std::move(r).value();
    b.ok = true;
  }
  return b;
}

TEST(LayoutInvarianceTest, SameGraphAndSameWalkInAnotherLayout) {
  const std::vector<core::Motion> clips = core::GenerateLocomotionSet();
  const Built a = Build(clips);
  const Built b = Build(Variant(clips));
  ASSERT_TRUE(a.ok && b.ok);
  const BuildReport& ra = a.out.report;
  const BuildReport& rb = b.out.report;
  EXPECT_EQ(ra.up_axis, "+Y");
  EXPECT_EQ(rb.up_axis, "+Z");
  EXPECT_NEAR(rb.body_length, ra.body_length, 1e-9 * ra.body_length);
  EXPECT_NEAR(rb.units_per_metre, ra.units_per_metre, 1e-9 * ra.units_per_metre);
  EXPECT_EQ(rb.frames_in, ra.frames_in);
  EXPECT_EQ(rb.candidate_transitions, ra.candidate_transitions);
  EXPECT_EQ(rb.transitions, ra.transitions);
  EXPECT_EQ(rb.nodes, ra.nodes);
  EXPECT_EQ(rb.edges, ra.edges);
  EXPECT_NEAR(rb.scc_share, ra.scc_share, 1e-12);
  EXPECT_NEAR(rb.threshold, ra.threshold, 1e-9);

  // A path in each file's own floor coordinates: (x, z) for Y up, (x, y) for the Z-up
  // variant (the same floor points).
  SynthesisRequest qa;
  qa.path = {{0, 0}, {300, 0}, {300, 300}};
  qa.deadline_ms = 60000;  // far from binding on a loaded machine: the expansions decide
  SynthesisRequest qb = qa;
  for (Eigen::Vector2d& p : qb.path) {
    const Eigen::Vector3d w = kToZUp * Eigen::Vector3d(p.x(), 0, p.y());
    p = {w.x(), w.y()};
  }
  auto wa = Synthesize(*a.out.graph, qa);
  auto wb = Synthesize(*b.out.graph, qb);
  ASSERT_TRUE(wa.ok()) << wa.error().message;
  ASSERT_TRUE(wb.ok()) << wb.error().message;
  EXPECT_EQ(wb->motion.num_frames(), wa->motion.num_frames());
  EXPECT_EQ(wb->report.transitions_used, wa->report.transitions_used);
  EXPECT_NEAR(wb->report.path_error_mean_bl, wa->report.path_error_mean_bl, 1e-9);
  EXPECT_NEAR(wb->report.progress, wa->report.progress, 1e-9);
  // Output in the variant's layout: its skeleton (static ROOT first), Z up, and every
  // joint where the original walk has it, turned Z-up.
  EXPECT_EQ(wb->motion.skeleton().joint(0).name, "ROOT");
  EXPECT_EQ(wb->motion.num_joints(), wa->motion.num_joints() + 1);
  EXPECT_LT(test::MaxJointDistance(wa->motion, wb->motion, kToZUp), 1e-6 * ra.body_length);
  for (int f = 0; f < wb->motion.num_frames(); f += 10)
    EXPECT_TRUE(wb->motion.rotation(f, 0).isApprox(Eigen::Quaterniond::Identity(), 1e-12));

  // The layout survives a save and load.
  auto loaded = ParseGraph(SerializeGraph(*b.out.graph, BuildParams{}, rb));
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  auto wc = Synthesize(*loaded->graph, qb);
  ASSERT_TRUE(wc.ok()) << wc.error().message;
  EXPECT_EQ(wc->motion.num_frames(), wb->motion.num_frames());
  EXPECT_LT(test::MaxJointDistance(wb->motion, wc->motion), 1e-9 * ra.body_length);
  ASSERT_NE(loaded->graph->database().skeleton->body(), nullptr);
  EXPECT_EQ(loaded->graph->database().skeleton->body()->up_axis, "+Z");
}

// The real cmu/ clips, every one written as BVH text (8 significant digits, as
// `mograph convert --relayout` writes) in the layout of every relayout kind at once:
// static root, 6 channels everywhere, bones along X, Z up, a tenth of the size, random
// Euler orders, other names. World positions move by up to 2.2e-7 bl through the
// text, and the float kernel's distances by up to 9e-8 bl^2, which used to flip
// near-ties of the local-minimum test and the threshold (403ca20: 15561 transitions
// against 15564, and walks 0.014 bl apart). The graph must be the same, transition for
// transition, and so must the four named quality paths' walks.
TEST(LayoutInvarianceTest, RealClipsInEveryOtherLayoutGiveTheSameGraphAndWalks) {
  if (test::BvhFiles("cmu").empty()) MOGRAPH_DATA_MISSING() << "cmu/ clips";
  auto loaded = LoadStage({test::DataDir() / "cmu"});
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  const ClipSet& original = loaded.value();
  auto steps = core::ParseRelayoutSpec("static-root,all-channels,bone-x,z-up,scale=0.1,orders=random,rename");
  ASSERT_TRUE(steps.ok()) << steps.error().message;
  ClipSet variant;
  variant.sources = original.sources;
  core::RelayoutResult first;
  for (const core::Motion& m : original.clips) {
    auto r = core::Relayout(m, steps.value());
    ASSERT_TRUE(r.ok()) << r.error().message;
    core::BvhWriteOptions write;
    write.precision = 8;
    auto back = core::ParseBvh(core::FormatBvh(r->motion, write), m.name());
    ASSERT_TRUE(back.ok()) << m.name() << ": " << back.error().message;
    variant.clips.push_back(std::move(back).value());
    variant.clips.back().set_name(m.name());
    if (variant.clips.size() == 1) first = std::move(r).value();
  }
  auto a = BuildGraph(original.clips, original.sources, BuildParams{});
  auto b = BuildGraph(std::move(variant.clips), variant.sources, BuildParams{});
  ASSERT_TRUE(a.ok()) << a.error().message;
  ASSERT_TRUE(b.ok()) << b.error().message;
  EXPECT_EQ(b->report.up_axis, "+Z");
  EXPECT_EQ(b->report.local_minima, a->report.local_minima);
  EXPECT_EQ(b->report.candidate_transitions, a->report.candidate_transitions);
  EXPECT_EQ(b->report.transitions, a->report.transitions);
  EXPECT_EQ(b->report.nodes, a->report.nodes);
  EXPECT_EQ(b->report.edges, a->report.edges);
  const auto& ta = a->graph->transitions();
  const auto& tb = b->graph->transitions();
  ASSERT_EQ(ta.size(), tb.size());
  int differ = 0;
  for (size_t i = 0; i < ta.size(); ++i)
    differ += ta[i].from_clip != tb[i].from_clip || ta[i].from_frame != tb[i].from_frame ||
              ta[i].to_clip != tb[i].to_clip || ta[i].to_frame != tb[i].to_frame;
  EXPECT_EQ(differ, 0) << "transitions at other frames";

  // The four named paths, each given in the variant's own floor coordinates ((x, y) of
  // its Z-up world, scaled): the same walks.
  for (const bench::NamedPath& np : bench::NamedPaths(a->report.units_per_metre)) {
    SynthesisRequest qa, qb;
    // Far from binding: the expansions decide, so a loaded machine (ctest -j2 beside
    // other builds) cannot stop a round early in one of the two and not the other.
    qa.deadline_ms = qb.deadline_ms = 60000;
    qa.path = np.points;
    for (const Eigen::Vector2d& p : np.points) {
      const Eigen::Vector3d w = first.world_scale * (first.world_rotation * Eigen::Vector3d(p.x(), 0, p.y()));
      qb.path.push_back({w.x(), w.y()});
    }
    auto wa = Synthesize(*a->graph, qa);
    auto wb = Synthesize(*b->graph, qb);
    ASSERT_TRUE(wa.ok()) << np.name << ": " << wa.error().message;
    ASSERT_TRUE(wb.ok()) << np.name << ": " << wb.error().message;
    EXPECT_EQ(wb->motion.num_frames(), wa->motion.num_frames()) << np.name;
    EXPECT_EQ(wb->report.transitions_used, wa->report.transitions_used) << np.name;
    EXPECT_NEAR(wb->report.path_error_mean_bl, wa->report.path_error_mean_bl, 1e-6) << np.name;
    EXPECT_NEAR(wb->report.progress, wa->report.progress, 1e-6) << np.name;
  }
}

}  // namespace
}  // namespace mg::graph
