// Graph file: round trip and rejection of corrupted files.
#include "graph/graph_file.h"

#include <gtest/gtest.h>

#include <bit>
#include <climits>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <thread>

#include "core/file_io.h"
#include "test_data.h"

namespace mg::graph {
namespace {

using core::Channel;

core::SkeletonPtr TestSkeleton() {
  std::vector<core::Joint> j(3);
  j[0].name = "Hips";
  j[0].channels = {Channel::kXposition, Channel::kYposition, Channel::kZposition,
                   Channel::kZrotation, Channel::kYrotation, Channel::kXrotation};
  j[1].name = "Left Leg:1";
  j[1].parent = 0;
  j[1].offset = {4, -2, 0};
  j[1].channels = {Channel::kZrotation, Channel::kXrotation, Channel::kYrotation};
  j[1].end_site = Eigen::Vector3d(0, -16, 1);
  j[2].name = "RightLeg";
  j[2].parent = 0;
  j[2].offset = {-4, -2, 0.5};
  j[2].channels = {Channel::kYposition, Channel::kZrotation, Channel::kYrotation, Channel::kXrotation};
  j[2].end_site = Eigen::Vector3d(0, -16, 1);
  auto sk = core::Skeleton::Create(std::move(j));
  EXPECT_TRUE(sk.ok());
  return std::make_shared<const core::Skeleton>(std::move(sk).value());
}

core::Motion WalkClip(const core::SkeletonPtr& sk, int frames, double speed, double phase, const std::string& name) {
  core::Motion m(sk, 1.0 / 30, frames);
  m.set_name(name);
  for (int f = 0; f < frames; ++f) {
    const double a = 0.5 * std::sin(0.3 * f + phase);
    m.translation(f, 0) = Eigen::Vector3d(0.1 * std::sin(0.1 * f), 18, speed * f);
    m.translation(f, 1) = Eigen::Vector3d(-4, -2 + 0.01 * f, 0.5);
    m.rotation(f, 0) = Eigen::Quaterniond(Eigen::AngleAxisd(0.01 * f, Eigen::Vector3d::UnitY()));
    m.rotation(f, 1) = Eigen::Quaterniond(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()));
    m.rotation(f, 2) = Eigen::Quaterniond(Eigen::AngleAxisd(-a, Eigen::Vector3d::UnitX()));
  }
  return m;
}

Transition T(int from_clip, int from_frame, int to_clip, int to_frame, float cost, double theta) {
  Transition t;
  t.from_clip = from_clip;
  t.from_frame = from_frame;
  t.to_clip = to_clip;
  t.to_frame = to_frame;
  t.cost = cost;
  t.align = {theta, 2.5, -3.25};
  return t;
}

struct Fixture {
  MotionGraphPtr graph;
  BuildParams params;
  BuildReport report;
};

const Fixture& Built() {
  static const Fixture fx = [] {
    Fixture f;
    auto db = std::make_shared<MotionDatabase>();
    auto sk = TestSkeleton();
    db->skeleton = sk;
    for (int c = 0; c < 3; ++c) {
      const std::string name = c == 2 ? "07_12#2" : "clip" + std::to_string(c);
      db->clips.push_back(WalkClip(sk, 50 + 10 * c, 1.0 + 0.1 * c, 0.7 * c, name));
      db->sources.push_back({name, "/data/" + name + ".bvh", 0x1234567890abcdefull + c, 3 * c, 120});
    }
    EXPECT_TRUE(db->Finalize().ok());
    GraphAssemblyOptions opt;
    opt.window_frames = 5;
    auto g = MotionGraph::Build(db, {T(0, 30, 1, 9, 0.01f, 0.1), T(1, 40, 2, 9, 0.02f, -0.2), T(2, 50, 0, 9, 0.03f, 3.0)}, opt);
    EXPECT_TRUE(g.ok()) << g.error().message;
    f.graph = g.value();
    f.params.fps = 30;
    f.params.window_s = 1.0 / 6;
    f.params.threshold = 0.042;
    f.params.contacts = false;
    f.params.mode = BuildMode::kCandidates;
    f.params.knn = 17;
    f.params.min_clip_frames = 12;
    f.params.trim_hygiene = false;
    f.params.up_axis = core::UpAxis::kZ;
    f.report.clips_in = 3;
    f.report.source_frames_in = 987;
    f.report.hygiene_findings = {"07_12: frames 1-1: every channel is 0", "09_10: rest pose"};
    f.report.rejected_clips = {"x: other skeleton"};
    f.report.pieces = 3;
    f.report.frames_in = 180;
    f.report.fps = 30;
    f.report.window_frames = 5;
    f.report.threshold = 0.042;
    f.report.threshold_units = 1.5;
    f.report.threshold_mode = "given";
    f.report.units_per_metre = 17.73;
    f.report.up_axis = "+Z";
    f.report.mode_used = "candidates";
    f.report.pairs_evaluated = 1234567890123ll;
    f.report.candidate_transitions = 3;
    f.report.transitions = 3;
    f.report.scc_share = 0.5;
    f.report.stages = {{"hygiene", 0.25}, {"transitions", 1.5}};
    f.report.total_seconds = 1.75;
    return f;
  }();
  return fx;
}

const std::string& Bytes() {
  static const std::string b = SerializeGraph(*Built().graph, Built().params, Built().report);
  return b;
}

void PutU64(std::string& b, size_t at, uint64_t v) {
  for (int k = 0; k < 8; ++k) b[at + k] = static_cast<char>((v >> (8 * k)) & 0xff);
}
// Recomputes both checksums so corruption inside the payload reaches the section parsers.
void FixChecksums(std::string& b) {
  if (b.size() < kGraphFileHeaderSize) return;
  PutU64(b, 24, Fnv1a64(std::string_view(b).substr(kGraphFileHeaderSize)));
  PutU64(b, 32, Fnv1a64(std::string_view(b).substr(0, 32)));
}

TEST(GraphFileTest, Fnv1a64KnownValues) {
  EXPECT_EQ(Fnv1a64(""), 0xcbf29ce484222325ull);
  EXPECT_EQ(Fnv1a64("a"), 0xaf63dc4c8601ec8cull);
  EXPECT_EQ(Fnv1a64("foobar"), 0x85944171f73967e8ull);
}

TEST(GraphFileTest, RoundTripKeepsGraphDataParamsAndStats) {
  const Fixture& fx = Built();
  const std::filesystem::path path = test::TempDir() / "round_trip.graph";
  ASSERT_TRUE(SaveGraph(*fx.graph, fx.params, fx.report, path).ok());
  auto loaded = LoadGraph(path);
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  const MotionGraph& a = *fx.graph;
  const MotionGraph& b = *loaded->graph;

  ASSERT_EQ(b.num_nodes(), a.num_nodes());
  ASSERT_EQ(b.num_edges(), a.num_edges());
  EXPECT_EQ(b.window_frames(), a.window_frames());
  EXPECT_EQ(b.default_start_node(), a.default_start_node());
  for (int n = 0; n < a.num_nodes(); ++n) {
    EXPECT_EQ(b.node(n).clip, a.node(n).clip);
    EXPECT_EQ(b.node(n).frame, a.node(n).frame);
  }
  for (int e = 0; e < a.num_edges(); ++e) {
    const Edge &x = a.edge(e), &y = b.edge(e);
    EXPECT_EQ(y.source, x.source);
    EXPECT_EQ(y.target, x.target);
    EXPECT_EQ(y.kind, x.kind);
    EXPECT_EQ(y.begin, x.begin);
    EXPECT_EQ(y.end, x.end);
    EXPECT_EQ(y.cost, x.cost);
    EXPECT_EQ(y.length, x.length);
    const auto sx = a.samples(x), sy = b.samples(y);
    ASSERT_EQ(sy.size(), sx.size());
    for (size_t q = 0; q < sx.size(); ++q) {
      EXPECT_EQ(sy[q].position, sx[q].position);
      EXPECT_EQ(sy[q].heading, sx[q].heading);
    }
  }
  ASSERT_EQ(b.transitions().size(), a.transitions().size());
  for (size_t t = 0; t < a.transitions().size(); ++t) {
    const Transition &x = a.transitions()[t], &y = b.transitions()[t];
    EXPECT_EQ(y.from_clip, x.from_clip);
    EXPECT_EQ(y.from_frame, x.from_frame);
    EXPECT_EQ(y.to_clip, x.to_clip);
    EXPECT_EQ(y.to_frame, x.to_frame);
    EXPECT_EQ(y.cost, x.cost);
    EXPECT_EQ(y.align.theta, x.align.theta);
    EXPECT_EQ(y.align.tx, x.align.tx);
    EXPECT_EQ(y.align.tz, x.align.tz);
  }
  // Database: skeleton, sources, frame data bit for bit.
  const MotionDatabase &da = a.database(), &dbb = b.database();
  EXPECT_EQ(dbb.frame_time, da.frame_time);
  ASSERT_EQ(dbb.skeleton->num_joints(), da.skeleton->num_joints());
  for (int j = 0; j < da.skeleton->num_joints(); ++j) {
    const core::Joint &x = da.skeleton->joint(j), &y = dbb.skeleton->joint(j);
    EXPECT_EQ(y.name, x.name);
    EXPECT_EQ(y.parent, x.parent);
    EXPECT_EQ(y.offset, x.offset);
    EXPECT_EQ(y.channels, x.channels);
    EXPECT_EQ(y.end_site.has_value(), x.end_site.has_value());
    if (x.end_site) {
      EXPECT_EQ(*y.end_site, *x.end_site);
    }
  }
  ASSERT_EQ(dbb.num_clips(), da.num_clips());
  for (int c = 0; c < da.num_clips(); ++c) {
    EXPECT_EQ(dbb.sources[c].name, da.sources[c].name);
    EXPECT_EQ(dbb.sources[c].path, da.sources[c].path);
    EXPECT_EQ(dbb.sources[c].source_checksum, da.sources[c].source_checksum);
    EXPECT_EQ(dbb.sources[c].source_first_frame, da.sources[c].source_first_frame);
    EXPECT_EQ(dbb.sources[c].source_fps, da.sources[c].source_fps);
    const core::Motion &x = da.clips[c], &y = dbb.clips[c];
    ASSERT_EQ(y.num_frames(), x.num_frames());
    EXPECT_EQ(y.name(), x.name());
    for (int f = 0; f < x.num_frames(); ++f) {
      for (int j = 0; j < x.num_joints(); ++j) EXPECT_EQ(y.rotation(f, j).coeffs(), x.rotation(f, j).coeffs());
      for (int s = 0; s < x.num_slots(); ++s) EXPECT_EQ(y.translation(f, s), x.translation(f, s));
    }
  }
  EXPECT_EQ(dbb.travel.joint, da.travel.joint);
  // Params and report.
  const BuildParams& p = loaded->params;
  EXPECT_EQ(p.fps, fx.params.fps);
  EXPECT_EQ(p.window_s, fx.params.window_s);
  ASSERT_TRUE(p.threshold.has_value());
  EXPECT_EQ(*p.threshold, 0.042);
  EXPECT_FALSE(p.contacts);
  EXPECT_EQ(p.mode, BuildMode::kCandidates);
  EXPECT_EQ(p.knn, 17);
  EXPECT_EQ(p.min_clip_frames, 12);
  EXPECT_FALSE(p.trim_hygiene);
  EXPECT_EQ(p.up_axis, core::UpAxis::kZ);
  const BuildReport& r = loaded->report;
  EXPECT_EQ(r.units_per_metre, 17.73);
  EXPECT_EQ(r.up_axis, "+Z");
  EXPECT_EQ(r.clips_in, 3);
  EXPECT_EQ(r.source_frames_in, 987);
  EXPECT_EQ(r.hygiene_findings, fx.report.hygiene_findings);
  EXPECT_EQ(r.rejected_clips, fx.report.rejected_clips);
  EXPECT_EQ(r.threshold_units, 1.5);
  EXPECT_EQ(r.threshold_mode, "given");
  EXPECT_EQ(r.mode_used, "candidates");
  EXPECT_EQ(r.pairs_evaluated, 1234567890123ll);
  ASSERT_EQ(r.stages.size(), 2u);
  EXPECT_EQ(r.stages[1].stage, "transitions");
  EXPECT_EQ(r.stages[1].seconds, 1.5);
  EXPECT_EQ(r.total_seconds, 1.75);
}

TEST(GraphFileTest, AutoThresholdStaysAuto) {
  BuildParams p = Built().params;
  p.threshold.reset();
  auto loaded = ParseGraph(SerializeGraph(*Built().graph, p, Built().report));
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  EXPECT_FALSE(loaded->params.threshold.has_value());
}

TEST(GraphFileTest, HeaderDescribesTheFile) {
  const std::string& b = Bytes();
  ASSERT_GT(b.size(), kGraphFileHeaderSize);
  EXPECT_EQ(b.substr(0, 8), std::string("MOGRAPH\0", 8));
  EXPECT_TRUE(LooksLikeGraphFile(b));
  EXPECT_FALSE(LooksLikeGraphFile("HIERARCHY\nROOT"));
  EXPECT_EQ(static_cast<uint8_t>(b[8]), kGraphFileVersion);
  EXPECT_EQ(static_cast<uint8_t>(b[12]), kGraphFileHeaderSize);
}

void ExpectRejected(const std::string& bytes, const std::string& needle) {
  auto r = ParseGraph(bytes);
  ASSERT_FALSE(r.ok()) << "accepted; expected '" << needle << "'";
  EXPECT_EQ(r.error().code, ErrorCode::kCorrupt);
  EXPECT_NE(r.error().message.find(needle), std::string::npos) << r.error().message;
  EXPECT_EQ(r.error().message.rfind("graph file: ", 0), 0u) << r.error().message;
}

TEST(GraphFileTest, RejectsEmptyFileAndWrongMagic) {
  ExpectRejected("", "empty file");
  std::string b = Bytes();
  b[0] = 'X';
  ExpectRejected(b, "bad magic");
  ExpectRejected("HIERARCHY\nROOT Hips\n", "bad magic");
  ExpectRejected("MOGR", "truncated");
}

TEST(GraphFileTest, RejectsWrongVersion) {
  std::string b = Bytes();
  b[8] = 3;
  ExpectRejected(b, "version 3, expected 1");
}

TEST(GraphFileTest, RejectsTruncationAtSeveralPoints) {
  const std::string& b = Bytes();
  for (size_t cut : {size_t{20}, size_t{39}, size_t{40}, size_t{41}, b.size() / 3, b.size() / 2, b.size() - 1}) {
    SCOPED_TRACE(cut);
    ExpectRejected(b.substr(0, cut), "truncated");
  }
  auto r = ParseGraph(b.substr(0, b.size() - 7));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("expected " + std::to_string(b.size()) + " bytes, got " + std::to_string(b.size() - 7)),
            std::string::npos)
      << r.error().message;
  ExpectRejected(b + "x", "trailing data");
}

TEST(GraphFileTest, RejectsBitFlipAnywhereInPayload) {
  const std::string& b = Bytes();
  std::mt19937 rng(7);
  std::vector<size_t> positions = {kGraphFileHeaderSize, b.size() - 1, b.size() / 2};
  for (int q = 0; q < 40; ++q)
    positions.push_back(kGraphFileHeaderSize + rng() % (b.size() - kGraphFileHeaderSize));
  for (size_t pos : positions) {
    std::string c = b;
    c[pos] ^= static_cast<char>(1 << (rng() % 8));
    SCOPED_TRACE(pos);
    ExpectRejected(c, "checksum mismatch");
  }
  // Header fields are covered by the header checksum.
  std::string h = b;
  h[16] ^= 0x01;  // payload size
  EXPECT_FALSE(ParseGraph(h).ok());
  h = b;
  h[27] ^= 0x10;  // payload checksum itself
  ExpectRejected(h, "checksum mismatch");
}

TEST(GraphFileTest, CorruptContentWithValidChecksumsIsRejectedByTheParsers) {
  std::string b = Bytes();
  // The first section tag "PARM" -> "PARX": required section missing.
  ASSERT_EQ(b.substr(kGraphFileHeaderSize, 4), "PARM");
  b[kGraphFileHeaderSize + 3] = 'X';
  FixChecksums(b);
  ExpectRejected(b, "section PARM missing");
}

TEST(GraphFileTest, RandomCorruptionNeverCrashes) {
  const std::string& b = Bytes();
  std::mt19937 rng(12345);
  int accepted = 0;
  for (int iter = 0; iter < 600; ++iter) {
    std::string c = b;
    const int mode = iter % 3;
    if (mode == 0) {
      c.resize(rng() % c.size());
    } else {
      const int flips = 1 + static_cast<int>(rng() % 4);
      for (int f = 0; f < flips; ++f) {
        const size_t pos = kGraphFileHeaderSize + rng() % (c.size() - kGraphFileHeaderSize);
        if (mode == 1) c[pos] ^= static_cast<char>(1 << (rng() % 8));
        else c[pos] = static_cast<char>(rng() & 0xff);
      }
      FixChecksums(c);  // reach the section parsers
    }
    auto r = ParseGraph(c);
    if (r.ok()) {
      ++accepted;  // a flip inside frame data can give a different but valid file
      EXPECT_GT(r->graph->num_nodes(), 0);
    } else {
      EXPECT_FALSE(r.error().message.empty());
    }
  }
  EXPECT_LT(accepted, 600);
}

// Offset of a section's content in a serialised file (the sections follow the header).
size_t SectionContent(const std::string& b, const char* tag) {
  size_t p = kGraphFileHeaderSize;
  while (p + 12 <= b.size()) {
    uint64_t size = 0;
    for (int k = 0; k < 8; ++k) size |= uint64_t(uint8_t(b[p + 4 + k])) << (8 * k);
    if (b.compare(p, 4, tag) == 0) return p + 12;
    p += 12 + size;
  }
  ADD_FAILURE() << "no section " << tag;
  return 0;
}
void PutI32(std::string& b, size_t at, int32_t v) {
  for (int k = 0; k < 4; ++k) b[at + k] = static_cast<char>((static_cast<uint32_t>(v) >> (8 * k)) & 0xff);
}
// TRAN content: i32 window frames, u32 count, then per transition i32 from_clip,
// from_frame, to_clip, to_frame, f32 cost, f64 theta, tx, tz (44 bytes).
size_t TransitionField(const std::string& b, int transition, int field_offset) {
  return SectionContent(b, "TRAN") + 8 + 44 * static_cast<size_t>(transition) + field_offset;
}

// Fuzzer findings (fuzz/graph_file_fuzz.cc): with valid checksums, transition frames near
// the int limits reached MotionGraph::Build, whose window arithmetic (from_frame + k,
// to_frame - k + 1) overflowed (UBSan: signed integer overflow).
TEST(GraphFileTest, TransitionFramesNearIntLimitsAreRejectedBeforeTheGraphIsBuilt) {
  const struct {
    int field_offset;
    int32_t value;
  } cases[] = {{4, INT32_MAX}, {4, INT32_MIN}, {12, INT32_MIN}, {12, INT32_MAX}, {12, -1}, {4, 60}};
  for (const auto& c : cases) {
    SCOPED_TRACE(std::to_string(c.field_offset) + ": " + std::to_string(c.value));
    std::string b = Bytes();
    PutI32(b, TransitionField(b, 0, c.field_offset), c.value);
    FixChecksums(b);
    ExpectRejected(b, "section TRAN: transition 0: frame ");
  }
}

TEST(GraphFileTest, TransitionClipOutOfRangeIsRejected) {
  for (int32_t clip : {3, -1, INT32_MAX}) {
    for (int field_offset : {0, 8}) {
      std::string b = Bytes();
      PutI32(b, TransitionField(b, 1, field_offset), clip);
      FixChecksums(b);
      ExpectRejected(b, "section TRAN: transition 1: clip ");
    }
  }
}

TEST(GraphFileTest, NonFiniteOrNegativeTransitionCostIsRejected) {
  for (float cost : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(), -0.5f}) {
    std::string b = Bytes();
    PutI32(b, TransitionField(b, 2, 16), std::bit_cast<int32_t>(cost));
    FixChecksums(b);
    ExpectRejected(b, "section TRAN: transition 2: cost ");
  }
  std::string b = Bytes();
  PutU64(b, TransitionField(b, 0, 28), std::bit_cast<uint64_t>(std::numeric_limits<double>::quiet_NaN()));  // tx
  FixChecksums(b);
  ExpectRejected(b, "section TRAN: transition 0: alignment out of range");
  b = Bytes();
  PutU64(b, TransitionField(b, 1, 20), std::bit_cast<uint64_t>(1e6));  // theta, radians
  FixChecksums(b);
  ExpectRejected(b, "section TRAN: transition 1: alignment out of range (theta 1000000");
}

// MotionGraph::Build keeps window_frames floor samples per transition: a small file with a
// huge window would make it allocate far more than the file (here 3 transitions x 10^6
// frames); the window is refused before any transition is read.
TEST(GraphFileTest, TransitionWindowBeyondTheFileSizeIsRejected) {
  std::string b = Bytes();
  PutI32(b, SectionContent(b, "TRAN"), 1000000);
  FixChecksums(b);
  ExpectRejected(b, "section TRAN: 3 transitions of 1000000-frame windows need 3000000 samples, more than 2 per byte");
  // A window larger than every clip but within the bound still fails cleanly in Build.
  b = Bytes();
  PutI32(b, SectionContent(b, "TRAN"), 200);
  FixChecksums(b);
  ExpectRejected(b, "no room for a 200-frame window");
}

// Blend windows from cost (graph/blend_window.h): a transition longer than the graph's
// window. Its windows go in the optional BLEN section, absent when every window is k.
std::string BytesWithLongerBlend() {
  const Fixture& fx = Built();
  std::vector<Transition> ts = fx.graph->transitions();
  ts[0].from_frame = 28;  // 8 frames from A_28 to B_10: the 5-frame match extended by 2 before, 1 after
  ts[0].to_frame = 10;
  ts[0].window = 8;
  GraphAssemblyOptions opt;
  opt.window_frames = fx.graph->window_frames();
  auto g = MotionGraph::Build(fx.graph->database_ptr(), ts, opt);
  EXPECT_TRUE(g.ok()) << g.error().message;
  return g.ok() ? SerializeGraph(*g.value(), fx.params, fx.report) : std::string();
}

bool HasSection(const std::string& b, const char* tag) {
  for (size_t p = kGraphFileHeaderSize; p + 12 <= b.size();) {
    uint64_t size = 0;
    for (int k = 0; k < 8; ++k) size |= uint64_t(uint8_t(b[p + 4 + k])) << (8 * k);
    if (b.compare(p, 4, tag) == 0) return true;
    p += 12 + size;
  }
  return false;
}

TEST(GraphFileTest, BlendWindowsRoundTripAndAreWrittenOnlyWhenOneIsLonger) {
  EXPECT_FALSE(HasSection(Bytes(), "BLEN"));  // every window k: the bytes of files before the section
  for (const Transition& t : Built().graph->transitions()) EXPECT_EQ(t.window, 5);
  const std::string b = BytesWithLongerBlend();
  ASSERT_TRUE(HasSection(b, "BLEN"));
  auto loaded = ParseGraph(b);
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  const MotionGraph& g = *loaded->graph;
  std::map<std::pair<int, int>, int> window;  // (from clip, from frame) -> window
  for (const Transition& t : g.transitions()) window[{t.from_clip, t.from_frame}] = t.window;
  EXPECT_EQ(window.at({0, 28}), 8);
  EXPECT_EQ(window.at({1, 40}), 5);
  EXPECT_EQ(window.at({2, 50}), 5);
  // The transition edge plays its 8 blended frames.
  int found = 0;
  for (int e = 0; e < g.num_edges(); ++e)
    if (g.edge(e).kind == EdgeKind::kTransition && g.edge(e).begin == 28) {
      EXPECT_EQ(g.edge(e).num_frames, 8);
      EXPECT_EQ(g.edge(e).end, 36);
      ++found;
    }
  EXPECT_EQ(found, 1);
  // Re-serialized, the same bytes.
  EXPECT_EQ(SerializeGraph(g, loaded->params, loaded->report), b);
}

TEST(GraphFileTest, CorruptBlendWindowsAreRejected) {
  const std::string good = BytesWithLongerBlend();
  ASSERT_FALSE(good.empty());
  const size_t at = SectionContent(good, "BLEN");
  std::string b = good;
  PutI32(b, at, 2);  // count
  FixChecksums(b);
  ExpectRejected(b, "section BLEN: 2 windows for 3 transitions");
  for (int32_t w : {0, -3, 1000001}) {
    b = good;
    PutI32(b, at + 4 + 4, w);  // transition 1's window
    FixChecksums(b);
    ExpectRejected(b, "section BLEN: transition 1: window " + std::to_string(w) + ", expected 1..1000000");
  }
  b = good;
  PutI32(b, at + 4, 1000000);  // within the range, far beyond the file
  FixChecksums(b);
  ExpectRejected(b, "section BLEN: blend windows need more than 2 samples per byte");
  b = good;
  PutI32(b, at + 4, 40);  // plausible but no room in the clips
  FixChecksums(b);
  ExpectRejected(b, "no room for a 40-frame window");
}

TEST(GraphFileTest, TranslationBeyondThePlausibleRangeIsRejected) {
  // CLIP content: f64 frame time, u32 clip count, then clip 0: name, path, u64 checksum,
  // i32 first frame, f64 fps, u32 frames, rotations (frames x joints x 4 f64), translations.
  const MotionDatabase& db = Built().graph->database();
  const core::Motion& m = db.clips[0];
  std::string b = Bytes();
  const size_t first_translation = SectionContent(b, "CLIP") + 8 + 4 + 4 + db.sources[0].name.size() + 4 +
                                   db.sources[0].path.size() + 8 + 4 + 8 + 4 +
                                   static_cast<size_t>(m.num_frames()) * m.num_joints() * 32;
  PutU64(b, first_translation + 8, std::bit_cast<uint64_t>(-1e13));  // frame 0 slot 0, y
  FixChecksums(b);
  ExpectRejected(b, "section CLIP: clip 'clip0': frame 0: translation not finite or beyond 1e12 file units");
  // The same position is accepted with an ordinary value (the offset is right).
  b = Bytes();
  PutU64(b, first_translation + 8, std::bit_cast<uint64_t>(17.5));
  FixChecksums(b);
  auto ok = ParseGraph(b);
  ASSERT_TRUE(ok.ok()) << ok.error().message;
  EXPECT_EQ(ok->graph->database().clips[0].translation(0, 0).y(), 17.5);
}

TEST(GraphFileTest, NonFiniteJointOffsetIsRejected) {
  // SKEL content: u32 joint count, then joint 0: name "Hips" (u32 4 + 4 bytes), i32 parent,
  // f64 offset x y z.
  std::string b = Bytes();
  const size_t offset_y = SectionContent(b, "SKEL") + 4 + 8 + 4 + 8;
  PutU64(b, offset_y, std::bit_cast<uint64_t>(std::numeric_limits<double>::infinity()));
  FixChecksums(b);
  ExpectRejected(b, "section SKEL: joint 0: offset not finite or beyond 1e12 file units");
}

TEST(GraphFileTest, LoadGraphReportsMissingFile) {
  auto r = LoadGraph(test::TempDir() / "does_not_exist.graph");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kNotFound);
}

TEST(GraphFileTest, SaveIsAtomicAndLeavesNoTempFiles) {
  const std::filesystem::path dir = test::TempDir() / "atomic";
  std::filesystem::create_directories(dir);
  ASSERT_TRUE(SaveGraph(*Built().graph, Built().params, Built().report, dir / "g.graph").ok());
  ASSERT_TRUE(SaveGraph(*Built().graph, Built().params, Built().report, dir / "g.graph").ok());
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    ++files;
    EXPECT_EQ(e.path().filename(), "g.graph");
  }
  EXPECT_EQ(files, 1);
  auto bytes = core::ReadFileToString(dir / "g.graph");
  ASSERT_TRUE(bytes.ok());
  EXPECT_EQ(bytes.value(), Bytes());
}

// core::AtomicFile (SaveGraph's writer): pieces written at their offsets, out of order
// and from two threads at once, make the file at Commit; a file never committed leaves
// nothing behind and the old file untouched.
TEST(GraphFileTest, AtomicFileWritesPiecesAtTheirOffsets) {
  const std::filesystem::path dir = test::TempDir() / "atomic_file";
  std::filesystem::create_directories(dir);
  std::string data(300000, '\0');
  for (size_t i = 0; i < data.size(); ++i) data[i] = static_cast<char>('a' + i * 7 % 26);
  const std::string_view all(data);
  {
    auto f = core::AtomicFile::Create(dir / "f");
    ASSERT_TRUE(f.ok()) << f.error().message;
    Status tail = Status::Ok();
    std::thread other([&] { tail = f->WriteAt(200000, all.substr(200000)); });
    ASSERT_TRUE(f->WriteAt(10, all.substr(10, 199990)).ok());
    other.join();
    ASSERT_TRUE(tail.ok());
    f->StartWriteback();
    ASSERT_TRUE(f->WriteAt(0, all.substr(0, 10)).ok());
    ASSERT_TRUE(f->Commit().ok());
    EXPECT_FALSE(f->Commit().ok());
  }
  auto bytes = core::ReadFileToString(dir / "f");
  ASSERT_TRUE(bytes.ok());
  EXPECT_EQ(bytes.value(), data);
  {
    auto g = core::AtomicFile::Create(dir / "f");
    ASSERT_TRUE(g.ok());
    ASSERT_TRUE(g->WriteAt(0, "new").ok());
  }  // dropped uncommitted
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) files += e.path().filename() != "f";
  EXPECT_EQ(files, 0);
  bytes = core::ReadFileToString(dir / "f");
  ASSERT_TRUE(bytes.ok());
  EXPECT_EQ(bytes.value(), data);
}

}  // namespace
}  // namespace mg::graph
