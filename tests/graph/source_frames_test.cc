// Source frames and graph frames (graph/source_frames.h) on clips whose ground truth is
// known: the built-in walks generated at 120 fps and cut to lengths whose resampled
// 30 fps piece ends half a graph frame past the source's last frame (length 4k + 3:
// duration (4k + 2) / 120 s = k + 0.5 graph frames, rounded up) or a quarter before it
// (length 4k + 2). The source rate is 4x the graph's, so graph frame f plays source
// frame 4f, except a piece's last frame, which plays the source's last frame when it
// would lie past it (core::Resample clamps the sample there). Also: the pieces' source
// lengths survive a graph file, and a file without them (older) or with a bad count is
// handled.
#include "graph/source_frames.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <regex>
#include <memory>
#include <string>

#include "core/bvh_reader.h"
#include "core/locomotion_generator.h"
#include "graph/build_stages.h"
#include "graph/graph_builder.h"
#include "graph/graph_file.h"
#include "test_data.h"

namespace mg::graph {
namespace {

struct Fixture {
  MotionGraphPtr graph;
  std::map<std::string, int> source_length;  // clip name -> frames of the cut source clip
};

const Fixture& Built() {
  static const std::unique_ptr<Fixture> f = [] {
    auto fx = std::make_unique<Fixture>();
    core::LocomotionOptions opt;
    opt.fps = 120;
    std::vector<core::Motion> clips;
    int i = 0;
    for (const core::Motion& m : core::GenerateLocomotionSet(opt)) {
      // Alternately past the end (4k + 3) and short of it (4k + 2).
      const int k = (m.num_frames() - 4) / 4;
      const int length = 4 * k + (i++ % 2 == 0 ? 3 : 2);
      core::Motion cut = m.Slice(0, length);
      cut.set_name(m.name());
      fx->source_length[m.name()] = length;
      clips.push_back(std::move(cut));
    }
    auto built = BuildGraph(std::move(clips), {}, BuildParams{});
    if (built.ok()) fx->graph = built->graph;
    else ADD_FAILURE() << built.error().message;
    return fx;
  }();
  return *f;
}

TEST(SourceFrames, APiecesLastFramePlaysTheSourcesLastFrame) {
  const Fixture& fx = Built();
  ASSERT_TRUE(fx.graph);
  const MotionDatabase& db = fx.graph->database();
  ASSERT_DOUBLE_EQ(1.0 / db.frame_time, 30.0);
  int past = 0, short_of = 0;
  for (int c = 0; c < db.num_clips(); ++c) {
    SCOPED_TRACE(db.sources[c].name);
    ASSERT_EQ(fx.source_length.count(db.sources[c].name), 1u) << "hygiene split or renamed a clip: the test's premise";
    ASSERT_EQ(db.sources[c].source_first_frame, 0) << "hygiene trimmed the clip's start: the test's premise";
    const int length = fx.source_length.at(db.sources[c].name);
    EXPECT_EQ(db.sources[c].source_frames, length);
    const int n = db.clips[c].num_frames();
    for (int f = 0; f + 1 < n; ++f) ASSERT_EQ(SourceFrameOf(db, c, f), 4 * f) << "frame " << f;
    if (length % 4 == 3) {
      // (length - 1) / 4 = k + 0.5 graph frames, rounded up: the last graph frame would lie
      // 2 source frames past the last one (the old estimate said length + 1).
      ASSERT_EQ(n - 1, (length + 1) / 4);
      EXPECT_EQ(SourceFrameOf(db, c, n - 1), length - 1);
      ++past;
    } else {
      ASSERT_EQ(n - 1, (length - 2) / 4);
      EXPECT_EQ(SourceFrameOf(db, c, n - 1), length - 2);
      ++short_of;
    }
    // A segment that plays the whole piece ends at most one past the file's last frame.
    std::vector<SegmentInfo> seg(1);
    seg[0].clip = db.sources[c].name;
    seg[0].end = n;
    AddSourceFrames(db, &seg);
    EXPECT_EQ(seg[0].source_begin, 0);
    EXPECT_EQ(seg[0].source_end, SourceFrameOf(db, c, n - 1) + 1);
    EXPECT_LE(seg[0].source_end, length);
  }
  EXPECT_GT(past, 0);
  EXPECT_GT(short_of, 0);
}

ClipPosition SourceFrame(int f) {
  ClipPosition p;
  p.source_frame = f;
  return p;
}
ClipPosition SourceTime(double t) {
  ClipPosition p;
  p.source_time_s = t;
  return p;
}

TEST(SourceFrames, RequestsNameOnlyFramesThePieceHolds) {
  const Fixture& fx = Built();
  ASSERT_TRUE(fx.graph);
  const MotionDatabase& db = fx.graph->database();
  for (int c = 0; c < db.num_clips(); ++c) {
    const std::string& name = db.sources[c].name;
    SCOPED_TRACE(name);
    const int length = fx.source_length.at(name), n = db.clips[c].num_frames();
    auto last = GraphFrameOfSource(db, "start", name, SourceFrame(length - 1));
    ASSERT_TRUE(last.ok()) << last.error().message;
    EXPECT_EQ(last->clip, c);
    EXPECT_EQ(last->frame, n - 1);
    auto mid = GraphFrameOfSource(db, "start", name, SourceFrame(40));
    ASSERT_TRUE(mid.ok()) << mid.error().message;
    EXPECT_EQ(mid->frame, 10);
    auto by_time = GraphFrameOfSource(db, "start", name, SourceTime(1.0));
    ASSERT_TRUE(by_time.ok()) << by_time.error().message;
    EXPECT_EQ(by_time->frame, 30);
    // One past the file's last frame is not in the graph (it was accepted while the
    // piece's end was only estimated); the message names the frames a request may name.
    auto past = GraphFrameOfSource(db, "start", name, SourceFrame(length));
    ASSERT_FALSE(past.ok());
    EXPECT_NE(past.error().message.find("start.source_frame: " + std::to_string(length) + " of clip '" + name +
                                        "' is not in the graph: its pieces keep source frames 0.." +
                                        std::to_string(length - 1)),
              std::string::npos)
        << past.error().message;
  }
}

// On real data (cmu/: files at their own rates, pieces cut by hygiene, resampled to the
// graph's 30 fps), checked against the files themselves: every piece's frames map into
// its file, and a piece that runs to its file's end plays the file's last frame last.
TEST(SourceFrames, RealPiecesEndOnTheirFilesLastFrames) {
  const auto files = test::BvhFiles("cmu");
  if (files.empty()) MOGRAPH_DATA_MISSING() << "cmu/ not found under " << test::DataDir();
  auto db = DatabaseFromFiles({test::DataDir() / "cmu"}, BuildParams{});
  ASSERT_TRUE(db.ok()) << db.error().message;
  std::map<std::string, int> file_frames;  // by file name
  for (const auto& f : files) {
    auto m = core::ReadBvhFile(f);
    ASSERT_TRUE(m.ok()) << m.error().message;
    file_frames[f.filename().string()] = m->num_frames();
  }
  int at_end = 0, estimate_past = 0;
  for (int c = 0; c < (*db)->num_clips(); ++c) {
    const ClipSource& s = (*db)->sources[c];
    SCOPED_TRACE(s.name + " (" + s.path + ")");
    const std::string file = std::filesystem::path(s.path).filename().string();
    ASSERT_EQ(file_frames.count(file), 1u);
    const int frames = file_frames.at(file), n = (*db)->clips[c].num_frames();
    ASSERT_GT(s.source_frames, 0);
    ASSERT_LE(s.source_first_frame + s.source_frames, frames);
    const int last = SourceFrameOf(**db, c, n - 1);
    EXPECT_EQ(SourceFrameOf(**db, c, 0), s.source_first_frame);
    EXPECT_LE(last, s.source_first_frame + s.source_frames - 1);
    // Short of the piece's end by less than one graph frame (in source frames).
    EXPECT_GT(last, s.source_first_frame + s.source_frames - 1 - s.source_fps * (*db)->frame_time);
    if (s.source_first_frame + s.source_frames == frames) {
      ++at_end;
      // The resampled length rounds: the last frame lies at most half a graph frame
      // past the file's end, and plays its last frame.
      const double unclamped = (s.source_first_frame / s.source_fps + (n - 1) * (*db)->frame_time) * s.source_fps;
      if (std::lround(unclamped) > frames - 1) {
        ++estimate_past;
        EXPECT_EQ(last, frames - 1);
      }
    }
  }
  std::printf("[ info ] cmu/: %d pieces, %d end at their file's end, %d of them where the unclamped estimate "
              "lies past it\n",
              (*db)->num_clips(), at_end, estimate_past);
  EXPECT_GT(at_end, 0);
}

// Offset of a section's content in a graph file (header, then tag u32 + size u64 + bytes).
size_t SectionContent(const std::string& bytes, const char* tag) {
  for (size_t off = kGraphFileHeaderSize; off + 12 <= bytes.size();) {
    uint64_t size = 0;
    std::memcpy(&size, bytes.data() + off + 4, 8);  // little-endian host (x86-64)
    if (bytes.compare(off, 4, tag) == 0) return off + 12;
    off += 12 + size;
  }
  return std::string::npos;
}

// Re-seals a graph file whose payload was edited: payload and header checksums.
void Reseal(std::string* bytes) {
  const uint64_t payload = Fnv1a64(std::string_view(*bytes).substr(kGraphFileHeaderSize));
  std::memcpy(bytes->data() + 24, &payload, 8);
  const uint64_t header = Fnv1a64(std::string_view(*bytes).substr(0, 32));
  std::memcpy(bytes->data() + 32, &header, 8);
}

TEST(SourceFrames, SurviveTheGraphFileAndOlderFilesLoadWithout) {
  const Fixture& fx = Built();
  ASSERT_TRUE(fx.graph);
  const std::string bytes = SerializeGraph(*fx.graph, BuildParams{}, BuildReport{});
  auto loaded = ParseGraph(bytes);
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  const MotionDatabase& a = fx.graph->database();
  const MotionDatabase& b = loaded->graph->database();
  ASSERT_EQ(a.num_clips(), b.num_clips());
  for (int c = 0; c < a.num_clips(); ++c) {
    EXPECT_EQ(b.sources[c].source_frames, a.sources[c].source_frames);
    EXPECT_EQ(SourceFrameOf(b, c, b.clips[c].num_frames() - 1), SourceFrameOf(a, c, a.clips[c].num_frames() - 1));
  }

  // Without the section (as written before it): loads, lengths unknown (0), and the
  // last frame's source frame is the unclamped estimate again.
  const size_t at = SectionContent(bytes, "SRCF");
  ASSERT_NE(at, std::string::npos);
  std::string renamed = bytes;
  std::memcpy(renamed.data() + at - 12, "XXXX", 4);  // an unknown tag: readers skip it
  Reseal(&renamed);
  auto older = ParseGraph(renamed);
  ASSERT_TRUE(older.ok()) << older.error().message;
  const MotionDatabase& o = older->graph->database();
  bool estimate_past_end = false;
  for (int c = 0; c < o.num_clips(); ++c) {
    EXPECT_EQ(o.sources[c].source_frames, 0);
    const int n = o.clips[c].num_frames();
    EXPECT_EQ(SourceFrameOf(o, c, n - 1), 4 * (n - 1));
    estimate_past_end = estimate_past_end || 4 * (n - 1) > fx.source_length.at(o.sources[c].name) - 1;
  }
  EXPECT_TRUE(estimate_past_end);

  // A count that disagrees with the CLIP section, or a negative length: refused, saying which.
  std::string bad_count = bytes;
  const uint32_t wrong = static_cast<uint32_t>(a.num_clips() + 1);
  std::memcpy(bad_count.data() + at, &wrong, 4);
  Reseal(&bad_count);
  auto refused = ParseGraph(bad_count);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().message.find("section SRCF"), std::string::npos) << refused.error().message;
  std::string negative = bytes;
  const int32_t minus = -5;
  std::memcpy(negative.data() + at + 4, &minus, 4);
  Reseal(&negative);
  auto refused2 = ParseGraph(negative);
  ASSERT_FALSE(refused2.ok());
  EXPECT_NE(refused2.error().message.find("-5 source frames"), std::string::npos) << refused2.error().message;
}

// The "source frames A..B" of DescribeFrames (the "outside clip" message of a graph
// frame out of range) are exactly the source frames a request may name in that piece:
// A and B are accepted and land in the piece, A - 1 and B + 1 are refused. Pieces whose
// resampled length rounds down (4k + 2) play source frame length - 2 last, yet name
// length - 1 (the file's last frame); a graph file without the pieces' source lengths
// (older) accepts up to half a graph frame past the estimated end, and says so too.
void ExpectDescribedFramesAccepted(const MotionDatabase& db, const std::map<std::string, int>* source_length) {
  const std::regex range("source frames (-?[0-9]+)\\.\\.(-?[0-9]+) at ");
  int rounded_down = 0;
  for (int c = 0; c < db.num_clips(); ++c) {
    const std::string& name = db.sources[c].name;
    const std::string described = DescribeFrames(db, c);
    SCOPED_TRACE(name + ": " + described);
    std::smatch m;
    ASSERT_TRUE(std::regex_search(described, m, range));
    const int first = std::stoi(m[1]), last = std::stoi(m[2]), n = db.clips[c].num_frames();
    auto at_first = GraphFrameOfSource(db, "start", name, SourceFrame(first));
    ASSERT_TRUE(at_first.ok()) << at_first.error().message;
    EXPECT_EQ(at_first->clip, c);
    EXPECT_EQ(at_first->frame, 0);
    auto at_last = GraphFrameOfSource(db, "start", name, SourceFrame(last));
    ASSERT_TRUE(at_last.ok()) << at_last.error().message;
    EXPECT_EQ(at_last->clip, c);
    EXPECT_EQ(at_last->frame, n - 1);
    EXPECT_FALSE(GraphFrameOfSource(db, "start", name, SourceFrame(first - 1)).ok());
    auto past = GraphFrameOfSource(db, "start", name, SourceFrame(last + 1));
    ASSERT_FALSE(past.ok());
    // The refusal names the same range.
    EXPECT_NE(past.error().message.find("keep source frames " + std::to_string(first) + ".." + std::to_string(last) + " "),
              std::string::npos)
        << past.error().message;
    if (source_length) {
      const int length = source_length->at(name);
      EXPECT_EQ(first, 0);
      EXPECT_EQ(last, length - 1);
      if (length % 4 == 2) {
        EXPECT_EQ(SourceFrameOf(db, c, n - 1), length - 2);
        ++rounded_down;
      }
    }
  }
  if (source_length) {
    EXPECT_GT(rounded_down, 0);
  }
}

TEST(SourceFrames, TheOutsideClipMessageNamesTheSourceFramesRequestsMayName) {
  const Fixture& fx = Built();
  ASSERT_TRUE(fx.graph);
  ExpectDescribedFramesAccepted(fx.graph->database(), &fx.source_length);
  // Without the pieces' source lengths (a graph file written before them).
  const std::string bytes = SerializeGraph(*fx.graph, BuildParams{}, BuildReport{});
  const size_t at = SectionContent(bytes, "SRCF");
  ASSERT_NE(at, std::string::npos);
  std::string older = bytes;
  std::memcpy(older.data() + at - 12, "XXXX", 4);
  Reseal(&older);
  auto loaded = ParseGraph(older);
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  ASSERT_EQ(loaded->graph->database().sources[0].source_frames, 0);
  ExpectDescribedFramesAccepted(loaded->graph->database(), nullptr);
}

}  // namespace
}  // namespace mg::graph
