#include "core/hygiene.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <map>

#include "core/bvh_reader.h"
#include "core/locomotion_generator.h"
#include "tests/core/layout_variants.h"
#include "test_data.h"

namespace mg::core {
namespace {

// A clean 4 s walk at 30 fps (121 frames) to damage in the ways real files are damaged.
Motion CleanWalk() { return GenerateWalk({"walk", 10.0, false, 4.0}); }

std::vector<HygieneFinding> OfKind(const HygieneReport& r, HygieneKind kind) {
  std::vector<HygieneFinding> out;
  for (const auto& f : r.findings)
    if (f.kind == kind) out.push_back(f);
  return out;
}

void ZeroFrame(Motion& m, int f) {
  for (int j = 0; j < m.num_joints(); ++j) m.rotation(f, j) = Eigen::Quaterniond::Identity();
  for (int s = 0; s < m.num_slots(); ++s) m.translation(f, s) = Eigen::Vector3d::Zero();
}

TEST(HygieneTest, CleanGeneratedClipsHaveNoFindings) {
  for (const Motion& m : GenerateLocomotionSet()) {
    const HygieneReport r = AnalyzeClip(m);
    EXPECT_TRUE(r.clean()) << m.name() << ": " << r.findings.front().description;
    EXPECT_EQ(r.num_frames, m.num_frames());
    EXPECT_GT(r.median_step, 0.0) << m.name();
    const auto pieces = CleanClip(m, r, 10);
    ASSERT_EQ(pieces.size(), 1u);
    EXPECT_EQ(pieces[0].num_frames(), m.num_frames());
    EXPECT_EQ(pieces[0].name(), m.name());
  }
}

TEST(HygieneTest, FindsAnInsertedRestPoseFrame) {
  Motion m = CleanWalk();
  // Frame 0 becomes the rest (T-) pose at the hips' place, as converters write it.
  for (int j = 0; j < m.num_joints(); ++j) m.rotation(0, j) = Eigen::Quaterniond::Identity();
  const HygieneReport r = AnalyzeClip(m);
  const auto rest = OfKind(r, HygieneKind::kRestPose);
  ASSERT_EQ(rest.size(), 1u);
  EXPECT_EQ(rest[0].first_frame, 0);
  EXPECT_EQ(rest[0].last_frame, 0);
  EXPECT_NE(rest[0].description.find("frame 0"), std::string::npos) << rest[0].description;
  EXPECT_EQ(r.findings.size(), 1u);
  const auto ranges = CleanRanges(m, r, 10);
  ASSERT_EQ(ranges.size(), 1u);
  EXPECT_EQ(ranges[0].begin, 1);
  EXPECT_EQ(ranges[0].end, m.num_frames());
}

TEST(HygieneTest, ARampAtTheStartIsNotARestPose) {
  // A fast but smooth start (the pose changes a lot over several frames) is motion.
  Motion m = CleanWalk();
  const Motion src = m;
  for (int f = 0; f < 6; ++f)
    for (int j = 1; j < m.num_joints(); ++j)
      m.rotation(f, j) = Eigen::Quaterniond::Identity().slerp(f / 6.0, src.rotation(6, j));
  EXPECT_TRUE(OfKind(AnalyzeClip(m), HygieneKind::kRestPose).empty());
}

TEST(HygieneTest, FindsZeroFramesAndSplitsAtThem) {
  Motion m = CleanWalk();
  for (int f : {50, 51, 52}) ZeroFrame(m, f);
  const HygieneReport r = AnalyzeClip(m);
  const auto zero = OfKind(r, HygieneKind::kZeroFrames);
  ASSERT_EQ(zero.size(), 1u);
  EXPECT_EQ(zero[0].first_frame, 50);
  EXPECT_EQ(zero[0].last_frame, 52);
  EXPECT_EQ(zero[0].description, "frames 50-52: Hips exactly at the world origin (frames written as zeros)");
  // Neither the jumps into and out of the zeros nor their repeats are reported again.
  EXPECT_EQ(r.findings.size(), 1u) << r.findings.back().description;
  const auto pieces = CleanClip(m, r, 10);
  ASSERT_EQ(pieces.size(), 2u);
  EXPECT_EQ(pieces[0].name(), "walk");
  EXPECT_EQ(pieces[1].name(), "walk#2");
  EXPECT_EQ(pieces[0].num_frames(), 50);
  EXPECT_EQ(pieces[1].num_frames(), m.num_frames() - 53);
  EXPECT_EQ(pieces[1].translation(0, 0), m.translation(53, 0));
}

TEST(HygieneTest, ZeroFramesAreFoundInAnyLayout) {
  // The same frames re-expressed with bones along local X (joint orients baked into the
  // rotations: no channel of the zero frames is 0 any more) and under a static root:
  // the same findings, so the same pieces.
  Motion m = CleanWalk();
  for (int f : {50, 51, 52}) ZeroFrame(m, f);
  const HygieneReport original = AnalyzeClip(m);
  for (const Motion& variant : {test::BoneX(m), test::WithStaticRoot(m)}) {
    const HygieneReport r = AnalyzeClip(variant);
    ASSERT_EQ(r.findings.size(), original.findings.size());
    for (size_t i = 0; i < r.findings.size(); ++i) {
      EXPECT_EQ(r.findings[i].kind, original.findings[i].kind);
      EXPECT_EQ(r.findings[i].first_frame, original.findings[i].first_frame);
      EXPECT_EQ(r.findings[i].last_frame, original.findings[i].last_frame);
    }
  }
}

TEST(HygieneTest, FindsAFrozenRunAndKeepsItsFirstFrame) {
  Motion m = CleanWalk();
  for (int f = 31; f <= 34; ++f) m.SetPose(f, m.GetPose(30));
  const HygieneReport r = AnalyzeClip(m);
  const auto frozen = OfKind(r, HygieneKind::kFrozen);
  ASSERT_EQ(frozen.size(), 1u);
  EXPECT_EQ(frozen[0].first_frame, 30);
  EXPECT_EQ(frozen[0].last_frame, 34);
  EXPECT_EQ(frozen[0].description, "frames 30-34: 5 identical frames (frozen capture)");
  const auto ranges = CleanRanges(m, r, 1);
  ASSERT_GE(ranges.size(), 2u);
  EXPECT_EQ(ranges[0].begin, 0);
  EXPECT_EQ(ranges[0].end, 31);  // frame 30 kept, its repeats 31..34 dropped
  EXPECT_EQ(ranges.back().end, m.num_frames());
}

TEST(HygieneTest, FindsATravelJointJumpAndCutsThere) {
  Motion m = CleanWalk();
  for (int f = 80; f < m.num_frames(); ++f) m.translation(f, 0).x() += 60.0;  // 60 cm in 1/30 s
  const HygieneReport r = AnalyzeClip(m);
  const auto jumps = OfKind(r, HygieneKind::kJump);
  ASSERT_EQ(jumps.size(), 1u);
  EXPECT_EQ(jumps[0].first_frame, 79);
  EXPECT_EQ(jumps[0].last_frame, 80);
  EXPECT_NE(jumps[0].description.find("Hips jumps"), std::string::npos) << jumps[0].description;
  EXPECT_EQ(r.travel_joint, 0);
  const auto ranges = CleanRanges(m, r, 1);
  ASSERT_EQ(ranges.size(), 2u);
  EXPECT_EQ(ranges[0].end, 80);
  EXPECT_EQ(ranges[1].begin, 80);
  // Short pieces are dropped: only the longer one survives min_frames = 50, named plainly.
  const auto pieces = CleanClip(m, r, 50);
  ASSERT_EQ(pieces.size(), 1u);
  EXPECT_EQ(pieces[0].num_frames(), 80);
  EXPECT_EQ(pieces[0].name(), "walk");
}

TEST(HygieneTest, AFastButSteadyClipHasNoJumps) {
  // Speed alone is no jump: the same clip played 4x faster (every 4th frame).
  Motion m = CleanWalk();
  Motion fast(m.skeleton_ptr(), m.frame_time(), 0);
  for (int f = 0; f < m.num_frames(); f += 4) fast.AppendPose(m.GetPose(f));
  EXPECT_TRUE(OfKind(AnalyzeClip(fast), HygieneKind::kJump).empty());
}

TEST(HygieneTest, AReportForAnotherClipGivesNoPieces) {
  Motion m = CleanWalk();
  HygieneReport r = AnalyzeClip(m);
  r.num_frames = m.num_frames() + 1;
  EXPECT_TRUE(CleanRanges(m, r, 1).empty());
  EXPECT_TRUE(AnalyzeClip(Motion(m.skeleton_ptr(), 1.0 / 30, 0)).clean());
}

// ---- Real data (skipped when absent). ----

class CmuHygieneTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    for (const auto& p : mg::test::BvhFiles("cmu")) {
      auto m = ReadBvhFile(p);
      if (!m.ok()) continue;
      (*reports_)[m->name()] = AnalyzeClip(*m);
      if (m->name() == "03_02") *clip_03_02_ = std::move(m).value();
    }
  }
  void SetUp() override {
    if (reports_->empty()) MOGRAPH_DATA_MISSING() << "no cmu/ data under " << mg::test::DataDir();
  }
  static const HygieneReport& Report(const std::string& name) { return reports_->at(name); }
  static inline std::map<std::string, HygieneReport>* reports_ = new std::map<std::string, HygieneReport>;
  static inline Motion* clip_03_02_ = new Motion;
};

TEST_F(CmuHygieneTest, EveryFileStartsWithTheConvertersTPose) {
  for (const auto& [name, r] : *reports_) {
    const auto rest = OfKind(r, HygieneKind::kRestPose);
    ASSERT_EQ(rest.size(), 1u) << name;
    EXPECT_EQ(rest[0].first_frame, 0) << name;
  }
}

TEST_F(CmuHygieneTest, ZeroFramesOf07_12And09_10) {
  const auto a = OfKind(Report("07_12"), HygieneKind::kZeroFrames);
  ASSERT_EQ(a.size(), 1u);
  EXPECT_EQ(a[0].first_frame, 1);
  EXPECT_EQ(a[0].last_frame, 1);
  EXPECT_EQ(a[0].description, "frame 1: Hips exactly at the world origin (frames written as zeros)");
  const auto b = OfKind(Report("09_10"), HygieneKind::kZeroFrames);
  ASSERT_EQ(b.size(), 1u);
  EXPECT_EQ(b[0].first_frame, 1);
  EXPECT_EQ(b[0].last_frame, 4);
  EXPECT_EQ(b[0].description, "frames 1-4: Hips exactly at the world origin (frames written as zeros)");
  // The teleports into and out of the zeros are not reported as jumps as well.
  EXPECT_TRUE(OfKind(Report("07_12"), HygieneKind::kJump).empty());
  EXPECT_TRUE(OfKind(Report("09_10"), HygieneKind::kJump).empty());
}

TEST_F(CmuHygieneTest, FrozenRunThenJumpIn03_02) {
  const HygieneReport& r = Report("03_02");
  const auto frozen = OfKind(r, HygieneKind::kFrozen);
  ASSERT_EQ(frozen.size(), 1u);
  // The README names frames 22-24; the file repeats the same row from frame 11 on.
  EXPECT_LE(frozen[0].first_frame, 22);
  EXPECT_EQ(frozen[0].last_frame, 24);
  const auto jumps = OfKind(r, HygieneKind::kJump);
  ASSERT_EQ(jumps.size(), 1u);
  EXPECT_EQ(jumps[0].first_frame, 24);
  EXPECT_EQ(jumps[0].last_frame, 25);
  // Cleaning keeps the long tail from frame 25 on as the main piece.
  const auto ranges = CleanRanges(*clip_03_02_, r, 30);
  ASSERT_FALSE(ranges.empty());
  EXPECT_EQ(ranges.back().begin, 25);
  EXPECT_EQ(ranges.back().end, clip_03_02_->num_frames());
}

TEST_F(CmuHygieneTest, OneFrameDiscontinuityIn05_16) {
  // The hips step ~0.12 units per frame around it, then 1.02 units from 466 to 467.
  const auto jumps = OfKind(Report("05_16"), HygieneKind::kJump);
  ASSERT_EQ(jumps.size(), 1u);
  EXPECT_EQ(jumps[0].first_frame, 466);
  EXPECT_EQ(jumps[0].last_frame, 467);
}

TEST_F(CmuHygieneTest, OrdinaryWalksHaveNothingButTheTPose) {
  for (const char* name : {"07_01", "07_02", "08_01", "09_01", "02_01"}) {
    const HygieneReport& r = Report(name);
    ASSERT_EQ(r.findings.size(), 1u) << name << ": " << r.findings.back().description;
    EXPECT_EQ(r.findings[0].kind, HygieneKind::kRestPose) << name;
  }
}

TEST(OtherConversionsHygieneTest, CleanLocomotionHasNoTPose) {
  int checked = 0;
  for (const char* sub : {"cmu_daz", "cmu_max"}) {
    for (const auto& p : mg::test::BvhFiles(sub)) {
      auto m = ReadBvhFile(p);
      ASSERT_TRUE(m.ok()) << m.error().message;
      const HygieneReport r = AnalyzeClip(*m);
      EXPECT_TRUE(OfKind(r, HygieneKind::kRestPose).empty()) << sub << "/" << m->name();
      EXPECT_TRUE(OfKind(r, HygieneKind::kJump).empty()) << sub << "/" << m->name();
      ++checked;
    }
  }
  if (checked == 0) MOGRAPH_DATA_MISSING() << "no cmu_daz/ or cmu_max/ data under " << mg::test::DataDir();
}

}  // namespace
}  // namespace mg::core
